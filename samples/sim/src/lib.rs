//! srtr-sim: simulators for the three machines of the SRTR paper (Holtz,
//! Guha, Biswas, IJCAI-18, section 5), a correction oracle that plays the
//! roboticist, and the experiments of its Tables 1–2 and Figures 7–8.
//!
//! The transition function of every robot is its `.rsm` file under
//! `samples/`, evaluated by srtr-core each tick; this crate supplies the
//! rest of the robot — the controllers of each state (the paper's emission
//! functions), the physics, and the scenarios — in [`runner`], [`soccer`]
//! and one module per machine. [`oracle`] finds corrections in failed
//! episodes, [`repair`] hands them to srtr-core's repair, and
//! [`experiments`] measures the result. Nothing here changes how srtr-core
//! repairs; this crate only calls it.

pub mod attacker;
pub mod cpu;
pub mod deflector;
pub mod docker;
pub mod experiments;
pub mod export;
pub mod oracle;
pub mod plot;
pub mod progress;
pub mod repair;
pub mod rng;
pub mod runner;
pub mod soccer;
