//! Batches of independent simulations in SIMD lanes across cores (Monte-Carlo studies).
