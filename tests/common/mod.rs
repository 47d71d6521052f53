//! Shared helpers of the integration tests: the two hand-written references and the reference CSV.

// Each test binary that declares `mod common` uses only part of these modules, so the unused rest
// would warn as dead code in that binary.
#[allow(dead_code)]
pub mod multibody;
#[allow(dead_code)]
pub mod paper_hand;
#[allow(dead_code)]
pub mod reference_csv;
