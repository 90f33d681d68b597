//! Test helpers shared by the integration tests and benchmarks.
pub mod planetary;
pub mod reference_data;
