//! The solvers shipped with mechgen, emitted by `mechgen generate` from `models/*.mech` and checked in
//! (`tests/fresh.rs` fails when one is stale).
#![no_std]

// The emitted files are prettyplease output; rustfmt would reformat them and make them stale.
#[rustfmt::skip]
#[path = "mcpherson_paper.rs"]
mod mcpherson_paper_impl;

pub use mcpherson_paper_impl::mcpherson_paper;

#[rustfmt::skip]
#[path = "mcpherson_exact.rs"]
mod mcpherson_exact_impl;

pub use mcpherson_exact_impl::mcpherson_exact;

#[rustfmt::skip]
#[path = "mcpherson_variant.rs"]
mod mcpherson_variant_impl;

pub use mcpherson_variant_impl::mcpherson_variant;

#[rustfmt::skip]
#[path = "double_wishbone.rs"]
mod double_wishbone_impl;

pub use double_wishbone_impl::double_wishbone;
