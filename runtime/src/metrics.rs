//! Ride and handling metrics computed while a simulation runs: streaming RMS and extrema, the
//! ISO 2631-1 Wk frequency weighting, and summary statistics of a set of samples.
