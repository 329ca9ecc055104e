//! The docker (paper, Figure 6b): a differential-drive robot and a charging
//! dock, the emission functions of samples/docker/docker.rsm, its scenarios
//! and its reality gap.
//!
//! The dock is at the origin and a robot docks by driving into it in the +x
//! direction. The robot starts 1.5–3 m away, anywhere sideways, facing
//! anywhere. S1Left and S1Right turn in place at 1.5 rad/s, S1Forward drives
//! at 0.4 m/s; the stage-2 states drive at 0.15 m/s, S2Left and S2Right
//! arcing at 0.6 rad/s. Success is reaching the dock within 3 cm of its
//! axis and 0.15 rad of its heading, within 40 seconds; touching it
//! otherwise is a failed docking.
//!
//! The reality gap: the test robot's wheels slip more (angular acceleration
//! 6 instead of 20 rad/s²) and its localisation lags by 3 ticks (0.15 s).
//! Turning in place then overshoots the tuning world's narrow dead band on
//! every try, and the robot rocks between S1Left and S1Right for ever.

use nalgebra::Vector2;
use srtr_core::eval::{Value, angle_mod};

use crate::rng::Rng;
use crate::runner::{Behavior, Gap, Outcome, vec2};

pub const SOURCE: &str = include_str!("../../docker/docker.rsm");

/// Seconds per tick (20 Hz: the docker's control loop is slow).
pub const DT: f64 = 0.05;

/// The constants that differ between worlds.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Physics {
    /// Linear (m/s²) and angular (rad/s²) acceleration.
    pub accel: f64,
    pub turn_accel: f64,
    /// Localisation delay, in ticks.
    pub latency: usize,
}

pub const TUNING_PHYSICS: Physics = Physics {
    accel: 1.0,
    turn_accel: 20.0,
    latency: 0,
};

pub const TEST_PHYSICS: Physics = Physics {
    accel: 1.0,
    turn_accel: 6.0,
    latency: 3,
};

#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Scenario {
    pub pos: Vector2<f64>,
    pub angle: f64,
}

#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Pose {
    pub pos: Vector2<f64>,
    pub angle: f64,
}

#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Mode {
    /// Forward speed (m/s) and turn rate (rad/s).
    Drive(f64, f64),
}

#[derive(Clone, Debug)]
pub struct World {
    pub physics: Physics,
    pub pose: Pose,
    pub speed: f64,
    pub turn_rate: f64,
    /// The last `latency + 1` poses, oldest first.
    history: Vec<Pose>,
    pub docked: bool,
    pub crashed: bool,
}

#[derive(Clone, Copy, Debug, Default)]
pub struct Docker;

const NAMES: &[&str] = &["robotLoc", "robotAng", "dockLoc", "dockAng"];

/// The dock's face: a robot whose centre reaches this x has arrived.
const DOCK_X: f64 = 0.0;
/// The charging contacts touch once the centre is this close to the face.
const CONTACT: f64 = 0.04;

impl World {
    pub fn new(physics: Physics, pose: Pose) -> World {
        World {
            physics,
            pose,
            speed: 0.0,
            turn_rate: 0.0,
            history: vec![pose; physics.latency + 1],
            docked: false,
            crashed: false,
        }
    }

    pub fn perceived(&self) -> Pose {
        self.history.first().copied().unwrap_or(self.pose)
    }

    /// One tick of the wheels under a speed and turn-rate command.
    pub fn step(&mut self, speed: f64, turn_rate: f64) {
        let p = self.physics;
        let dv = p.accel * DT;
        self.speed += (speed - self.speed).clamp(-dv, dv);
        let dw = p.turn_accel * DT;
        self.turn_rate += (turn_rate - self.turn_rate).clamp(-dw, dw);
        let heading = Vector2::new(self.pose.angle.cos(), self.pose.angle.sin());
        let before = self.pose.pos;
        self.pose.pos += heading * self.speed * DT;
        self.pose.angle = angle_mod(self.pose.angle + self.turn_rate * DT);
        let reach = DOCK_X - CONTACT;
        if before.x < reach && self.pose.pos.x >= reach && self.pose.pos.y.abs() < 0.3 {
            let aligned = self.pose.pos.y.abs() < 0.03 && self.pose.angle.abs() < 0.15;
            self.docked = aligned;
            self.crashed = !aligned;
        }
        self.history.push(self.pose);
        if self.history.len() > p.latency + 1 {
            self.history.remove(0);
        }
    }
}

impl Behavior for Docker {
    type Scenario = Scenario;
    type World = World;
    type Mode = Mode;

    fn name(&self) -> &'static str {
        "docker"
    }

    fn source(&self) -> &'static str {
        SOURCE
    }

    fn mode(&self, state: &str) -> Option<Mode> {
        Some(Mode::Drive(
            match state {
                "S1Forward" => 0.4,
                "S2Left" | "S2Forward" | "S2Right" => 0.15,
                "Start" | "S1Left" | "S1Right" | "End" => 0.0,
                _ => return None,
            },
            match state {
                "S1Left" => 1.5,
                "S1Right" => -1.5,
                "S2Left" => 0.6,
                "S2Right" => -0.6,
                _ => 0.0,
            },
        ))
    }

    fn observation_names(&self) -> &'static [&'static str] {
        NAMES
    }

    fn scenario(&self, rng: &mut Rng) -> Scenario {
        Scenario {
            pos: Vector2::new(rng.uniform(-3.0, -1.5), rng.uniform(-1.5, 1.5)),
            angle: rng.uniform(-std::f64::consts::PI, std::f64::consts::PI),
        }
    }

    fn world(&self, scenario: &Scenario, gap: Gap) -> World {
        let physics = match gap {
            Gap::Tuning => TUNING_PHYSICS,
            Gap::Test => TEST_PHYSICS,
        };
        World::new(
            physics,
            Pose {
                pos: scenario.pos,
                angle: scenario.angle,
            },
        )
    }

    fn observe(&self, world: &World, out: &mut [Value]) {
        let seen = world.perceived();
        out[0] = vec2(seen.pos);
        out[1] = Value::Num(seen.angle);
        out[2] = vec2(Vector2::new(DOCK_X, 0.0));
        out[3] = Value::Num(0.0);
    }

    fn act(&self, world: &mut World, mode: Mode, _entered: bool) {
        let Mode::Drive(speed, turn_rate) = mode;
        world.step(speed, turn_rate);
    }

    fn outcome(&self, world: &World) -> Outcome {
        if world.docked {
            Outcome::Success
        } else if world.crashed || world.pose.pos.x > 0.5 || world.pose.pos.norm() > 6.0 {
            Outcome::Failure
        } else {
            Outcome::Running
        }
    }

    fn max_ticks(&self) -> u64 {
        800
    }

    fn dt(&self) -> f64 {
        DT
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_wheels_respect_their_acceleration_limits() {
        let mut world = World::new(
            TEST_PHYSICS,
            Pose {
                pos: Vector2::new(-3.0, 0.0),
                angle: 0.0,
            },
        );
        let mut previous = (world.speed, world.turn_rate);
        for _ in 0..40 {
            world.step(5.0, 5.0);
            assert!((world.speed - previous.0).abs() <= TEST_PHYSICS.accel * DT + 1e-12);
            assert!((world.turn_rate - previous.1).abs() <= TEST_PHYSICS.turn_accel * DT + 1e-12);
            previous = (world.speed, world.turn_rate);
        }
    }
}
