//! ⑧ What a person looks at: SVG plots and the self-contained HTML report.

pub mod html;
pub mod robot_view;
pub mod svg;
