//! The world around the controller: the plant of (1) with the damping of (87), the references
//! (89)–(91), the disturbances (92), sensors and actuators, and the laws quadctl flies.

pub mod actuators;
pub mod disturbance;
pub mod law;
pub mod plant;
pub mod reference;
pub mod sensors;
pub mod trajectory;
