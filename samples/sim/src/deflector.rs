//! The deflector (paper, Figure 6a): the emission functions of
//! samples/deflector/deflector.rsm, its scenarios and its reality gap.
//!
//! A team mate on the wing passes the ball towards a point near the
//! deflector, which stands in front of the goal. Setup drives to the pose at
//! which the kicker meets the ball's path facing the goal (recomputed every
//! tick from the ball's perceived path); Wait holds it; Kick holds it with
//! the kicker armed; End stands still. The kicker sends the ball off at
//! [`crate::soccer::KICK_SPEED`] along the robot's heading, whatever the
//! ball's incoming velocity, so a kick that connects in time scores. Success
//! is a goal within six seconds.
//!
//! The reality gap: in the test world perception lags by 5 ticks (83 ms),
//! the ball rolls with less friction (0.3 instead of 0.5 m/s², so passes
//! arrive faster), and the robot accelerates and turns more sluggishly. A
//! kicker armed at the last moment by the tuning world's timing is armed
//! after the ball has already arrived.

use nalgebra::Vector2;
use srtr_core::eval::Value;

use crate::rng::Rng;
use crate::runner::{Behavior, Gap, Outcome, vec2};
use crate::soccer::{
    self, BALL_RADIUS, Ball, Command, DT, PLANNING, Physics, ROBOT_RADIUS, Robot, Snapshot, Soccer,
};

pub const SOURCE: &str = include_str!("../../deflector/deflector.rsm");

pub const TEST_PHYSICS: Physics = Physics {
    ball_friction: 0.3,
    robot_speed: 2.0,
    robot_accel: 2.4,
    robot_turn_rate: 6.0,
    robot_turn_accel: 20.0,
    latency: 4,
    gyro_bias: 0.0,
    gyro_noise: 0.0,
};

#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Scenario {
    pub robot: Vector2<f64>,
    pub robot_angle: f64,
    /// Where the pass is aimed.
    pub target: Vector2<f64>,
    pub ball: Vector2<f64>,
    pub ball_vel: Vector2<f64>,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Mode {
    Idle,
    Receive,
    Kick,
}

#[derive(Clone, Debug)]
pub struct World {
    pub soccer: Soccer,
    pub target: Vector2<f64>,
    pub time_in_kick: f64,
    /// The machine reached End.
    pub ended: bool,
}

#[derive(Clone, Copy, Debug, Default)]
pub struct Deflector;

const NAMES: &[&str] = &[
    "ballLoc",
    "ballVel",
    "robotLoc",
    "robotAng",
    "receiveLoc",
    "receiveAng",
    "timeInKick",
    "kicked",
];

/// Where the ball's centre passes in front of the robot's centre when it
/// meets the kicker.
const CONTACT: f64 = ROBOT_RADIUS + BALL_RADIUS + 0.01;

/// The receiving pose for what the robot sees: the robot's centre and
/// heading such that the ball's path crosses the kicker, facing the goal.
fn receive_pose(seen: &Snapshot, target: Vector2<f64>) -> (Vector2<f64>, f64) {
    let ball = seen.ball;
    let speed = ball.vel.norm();
    let meet = if speed > 0.1 {
        let dir = ball.vel / speed;
        ball.pos + dir * (target - ball.pos).dot(&dir).max(0.0)
    } else {
        target
    };
    let angle = soccer::bearing(meet, Soccer::goal());
    let heading = Vector2::new(angle.cos(), angle.sin());
    (meet - heading * CONTACT, angle)
}

impl Behavior for Deflector {
    type Scenario = Scenario;
    type World = World;
    type Mode = Mode;

    fn name(&self) -> &'static str {
        "deflector"
    }

    fn source(&self) -> &'static str {
        SOURCE
    }

    fn mode(&self, state: &str) -> Option<Mode> {
        Some(match state {
            "End" => Mode::Idle,
            "Setup" | "Wait" => Mode::Receive,
            "Kick" => Mode::Kick,
            _ => return None,
        })
    }

    fn observation_names(&self) -> &'static [&'static str] {
        NAMES
    }

    fn scenario(&self, rng: &mut Rng) -> Scenario {
        let robot = Vector2::new(rng.uniform(1.5, 3.0), rng.uniform(-1.0, 1.0));
        let target = robot + Vector2::new(rng.uniform(-0.15, 0.15), rng.uniform(-0.15, 0.15));
        let side = if rng.unit() < 0.5 { -1.0 } else { 1.0 };
        let ball = Vector2::new(rng.uniform(2.5, 4.2), side * rng.uniform(2.0, 2.8));
        // The passer aims at the target and plays the ball to arrive there
        // at 1.5–2.5 m/s under the friction it knows (the tuning world's).
        let arrive = rng.uniform(1.5, 2.5);
        let distance = (target - ball).norm();
        let speed = (arrive * arrive + 2.0 * PLANNING.ball_friction * distance).sqrt();
        Scenario {
            robot,
            robot_angle: soccer::bearing(robot, Soccer::goal()) + rng.uniform(-0.5, 0.5),
            target,
            ball,
            ball_vel: (target - ball) / distance * speed,
        }
    }

    fn world(&self, scenario: &Scenario, gap: Gap) -> World {
        let physics = match gap {
            Gap::Tuning => PLANNING,
            Gap::Test => TEST_PHYSICS,
        };
        let ball = Ball {
            pos: scenario.ball,
            vel: scenario.ball_vel,
        };
        let robot = Robot {
            pos: scenario.robot,
            vel: Vector2::zeros(),
            angle: scenario.robot_angle,
            turn_rate: 0.0,
        };
        World {
            soccer: Soccer::new(physics, ball, robot, 0),
            target: scenario.target,
            time_in_kick: 0.0,
            ended: false,
        }
    }

    fn observe(&self, world: &World, out: &mut [Value]) {
        let seen = world.soccer.perceived();
        let (receive, angle) = receive_pose(&seen, world.target);
        out[0] = vec2(seen.ball.pos);
        out[1] = vec2(seen.ball.vel);
        out[2] = vec2(seen.robot.pos);
        out[3] = Value::Num(seen.robot.angle);
        out[4] = vec2(receive);
        out[5] = Value::Num(angle);
        out[6] = Value::Num(world.time_in_kick);
        out[7] = Value::Bool(world.soccer.kicked);
    }

    fn act(&self, world: &mut World, mode: Mode, entered: bool) {
        let seen = world.soccer.perceived();
        let (receive, angle) = receive_pose(&seen, world.target);
        let hold = Command {
            vel: soccer::move_to(&seen.robot, receive, Vector2::zeros()),
            turn_rate: soccer::turn_to(&seen.robot, angle),
            kick: false,
            dribble: false,
        };
        let command = match mode {
            Mode::Idle => {
                world.ended = true;
                Command::stop()
            }
            Mode::Receive => hold,
            Mode::Kick => Command { kick: true, ..hold },
        };
        world.time_in_kick = match mode {
            Mode::Kick if !entered => world.time_in_kick + DT,
            _ => 0.0,
        };
        world.soccer.step(command);
    }

    fn outcome(&self, world: &World) -> Outcome {
        let s = &world.soccer;
        if s.scored {
            Outcome::Success
        } else if s.out || (world.ended && !s.kicked) || s.ball.vel.norm() < 0.05 {
            Outcome::Failure
        } else {
            Outcome::Running
        }
    }

    fn max_ticks(&self) -> u64 {
        360
    }

    fn dt(&self) -> f64 {
        DT
    }
}
