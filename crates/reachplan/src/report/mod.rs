//! ⑧ What a person looks at: SVG plots (and, later, the HTML report).

pub mod svg;
