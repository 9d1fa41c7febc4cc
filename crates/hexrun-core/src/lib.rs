//! hexrun-core: the sagittal-plane hexapedal runner of Seipel-style serial elastic actuation
//! (the paper in `shared/paper.md`), with no Python in it.
//!
//! Everything is dimensionless (m = g = h0 = 1; Table I). The engine integrates with a fixed RK4
//! step and locates touchdown, lift-off, stick/slip and apex events inside the step.
//!
//! ```
//! use hexrun_core::{ModelParams, Simulator, BodyState};
//! let mut sim = Simulator::new(ModelParams::default()).unwrap();
//! sim.reset(BodyState { z: 1.05, xd: 0.9, ..Default::default() }, 2.5);
//! sim.step(1.0);
//! assert!(sim.failure().is_none());
//! ```
#![warn(missing_docs)]

pub mod analysis;
pub mod continuation;
pub mod events;
pub mod interval;
pub mod isa;
pub mod lanes;
pub mod limits;
pub mod model;
pub mod params;
pub mod pool;
pub mod record;
pub mod sim;
pub mod study;
pub mod sweep;
pub mod terrain;

pub use analysis::{find_fixed_point, Apex, FixedPointOptions, PeriodicOrbit};
pub use model::{Contact, Leg, LegForce, NUM_LEGS};
pub use params::{Feedforward, LegParams, LegPosition, ModelParams, ParamError, PhysicalScale, SlipParams};
pub use sim::{
    BodyState, EnergyAccount, Event, EventKind, EventLocation, Failure, Frame, Impulse, SimConfig, SimState,
    Simulator, StopAt, WorkCounters, H_MAX, H_MIN,
};
pub use terrain::{RiserContact, Terrain};
