//! CRISP: primitive-informed parsing, the two-level hierarchy, the trainer and its baselines.
//!
//! Part of CRISP Workbench. Headless: the CLI, the workbench and the tests drive it the same
//! way. So far: [`pip`] (Algorithm 1 of the paper, the authors' variant, and RPL's fixed-window
//! parsing), with the full per-attempt trace the workbench's PIP stepper shows.

pub mod pip;
