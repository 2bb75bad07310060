//! One integration-test binary made of modules (as nalgebra does).
mod path;
