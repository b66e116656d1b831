//! Upload benchmark (being written).
fn main() {}
