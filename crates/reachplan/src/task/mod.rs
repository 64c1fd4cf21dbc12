//! Targets and scenes.
