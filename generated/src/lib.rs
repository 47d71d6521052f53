//! The solvers shipped with mechgen, emitted by `mechgen generate` from `models/*.mech`.
