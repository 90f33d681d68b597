//! Test helpers shared by the integration tests and benchmarks.
pub mod planetary;
