//! The simulated robot's control loop without the network: one tick is the scheduled pushes,
//! the sensors, the controller, then the physics for one control period under the controller's
//! held output (the zero-order hold of [`World::advance`]); at a touchdown the controller picks
//! the step's controls and the world applies the impact map with them.
//!
//! `footfall bench stack` runs this loop; the sim node runs the bridge's control loop over
//! `footfall_bridge::SimHardware`, which walks the same walk bit for bit (a test checks it).

use footfall_controller::{Controller, ControllerConfig, Measurement, Touchdown};
use footfall_model::Walker;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

use crate::{
    measure_into, Advance, OdometryError, OdometryErrorConfig, SensorNoise, SimError, World,
};

/// The true world, the controller that drives it, its sensors and the scheduled pushes.
///
/// ```
/// use footfall_controller::ControllerConfig;
/// use footfall_model::gait::starting_gait;
/// use footfall_model::poincare::Settings;
/// use footfall_model::ModelKind;
/// use footfall_sim::{Advance, SensorNoise, SimRobot, World};
///
/// let (walker, gait) = starting_gait(ModelKind::Cgw, 0.0524, &Settings::default()).unwrap();
/// let world = World::new(walker, &gait.x, &gait.u).unwrap();
/// let mut robot = SimRobot::new(world, ControllerConfig::default(), &gait.u, SensorNoise::zero(), 1);
/// let td = loop {
///     let out = robot.tick(1e-3, |_| Ok::<(), ()>(())).unwrap();
///     if let Advance::Touchdown { .. } = out {
///         break robot.touchdown().unwrap();
///     }
/// };
/// assert_eq!(td.step, 1);
/// assert_eq!(robot.world().step_index(), 1);
/// ```
#[derive(Debug, Clone)]
pub struct SimRobot {
    world: World,
    ctl: Controller,
    noise: SensorNoise,
    rng: ChaCha8Rng,
    m: Measurement,
    force: Vec<f64>,
    /// Pushes sorted by time: [time s, horizontal impulse at the hip N s].
    pushes: PushSchedule,
    odometry: OdometryError,
    seed: u64,
}

/// The seed of the odometry errors' stream, from the sensors' seed (a stream of its own, so
/// that the sensor noise is the same with and without odometry error).
pub fn odometry_seed(seed: u64) -> u64 {
    seed ^ 0x0d0_e7a7_0d0e
}

impl SimRobot {
    /// The controller starts from the world's state with the controls `u0` of touchdown 0;
    /// the sensor noise is drawn from a ChaCha8 stream seeded with `seed`.
    pub fn new(
        world: World,
        config: ControllerConfig,
        u0: &[f64],
        noise: SensorNoise,
        seed: u64,
    ) -> SimRobot {
        let walker = world.walker().clone();
        let k = walker.chain().dynamic_dof();
        let ctl = Controller::new(walker, config, world.state(), u0.to_vec());
        SimRobot {
            world,
            ctl,
            noise,
            rng: ChaCha8Rng::seed_from_u64(seed),
            m: Measurement {
                t: 0.0,
                encoders: vec![0.0; k],
                imu_angle: 0.0,
                imu_rate: 0.0,
                contact: [true, false],
            },
            force: vec![0.0; k],
            pushes: PushSchedule::default(),
            odometry: OdometryError::new(OdometryErrorConfig::default(), k, odometry_seed(seed)),
            seed,
        }
    }

    /// Odometry errors of `cfg` (slip at touchdown, encoder and gyro biases), drawn from their
    /// own stream seeded by [`odometry_seed`] of the robot's seed.
    pub fn with_odometry_error(mut self, cfg: OdometryErrorConfig) -> SimRobot {
        let k = self.m.encoders.len();
        self.odometry = OdometryError::new(cfg, k, odometry_seed(self.seed));
        self
    }

    /// Schedule pushes: [time s, horizontal impulse at the hip N s] (see [`World::push`]).
    pub fn with_pushes(mut self, pushes: &[[f64; 2]]) -> SimRobot {
        self.pushes = PushSchedule::new(pushes);
        self
    }

    /// One control tick of `dt` seconds: the pushes that are due, the sensors, the controller;
    /// then `between(self)`, which sees this tick's measurement and commanded force with the
    /// world still at the tick's start (a node publishes them there); then the physics for `dt`
    /// under the held force. An error of `between` ends the tick before the physics.
    pub fn tick<E>(
        &mut self,
        dt: f64,
        between: impl FnOnce(&SimRobot) -> Result<(), E>,
    ) -> Result<Advance, E> {
        self.pushes.apply_due(&mut self.world);
        measure_into(&self.world, &self.noise, &mut self.rng, &mut self.m);
        self.odometry.bias(&mut self.m);
        self.ctl.tick(&self.m, &mut self.force);
        between(self)?;
        Ok(self.world.advance(dt, &self.force))
    }

    /// After [`Advance::Touchdown`]: read the sensors at the touchdown, let the controller
    /// choose the step's controls, apply the impact map with them (the new stance foot slipping
    /// as the odometry error says, unknown to the controller) and hold the controller's force
    /// for the next tick.
    pub fn touchdown(&mut self) -> Result<Touchdown, SimError> {
        measure_into(&self.world, &self.noise, &mut self.rng, &mut self.m);
        self.odometry.bias(&mut self.m);
        let td = self.ctl.touchdown(&self.m);
        let slip = self.odometry.slip(step_length(&self.world));
        self.world.apply_impact_slipping(&td.u, slip)?;
        self.force.copy_from_slice(&td.force);
        Ok(td)
    }

    pub fn world(&self) -> &World {
        &self.world
    }

    pub fn controller(&self) -> &Controller {
        &self.ctl
    }

    /// The controller, to give it plans and the planner's liveliness.
    pub fn controller_mut(&mut self) -> &mut Controller {
        &mut self.ctl
    }

    /// The last sensor readings.
    pub fn measurement(&self) -> &Measurement {
        &self.m
    }

    /// The generalized force the controller holds over the current tick.
    pub fn force(&self) -> &[f64] {
        &self.force
    }
}

/// The kinematic step length at a touchdown: the swing foot's x ahead of the stance foot's, m.
pub fn step_length(world: &World) -> f64 {
    world.swing_foot()[0] - world.stance_foot()[0]
}

/// Scheduled pushes, [time s, horizontal impulse at the hip N s] (see [`World::push`]), in time
/// order; each is applied once, at the first tick at or after its time.
#[derive(Debug, Clone, Default)]
pub struct PushSchedule {
    pushes: Vec<[f64; 2]>,
    next: usize,
}

impl PushSchedule {
    /// The schedule of `pushes`, in any order.
    pub fn new(pushes: &[[f64; 2]]) -> PushSchedule {
        let mut pushes = pushes.to_vec();
        pushes.sort_by(|a, b| a[0].total_cmp(&b[0]));
        PushSchedule { pushes, next: 0 }
    }

    /// Apply to `world` the pushes due at its time that have not been applied yet.
    pub fn apply_due(&mut self, world: &mut World) {
        let t = world.time();
        while self.next < self.pushes.len() && self.pushes[self.next][0] <= t {
            let impulse = self.pushes[self.next][1];
            world.push(impulse);
            tracing::info!(t, impulse, "push");
            self.next += 1;
        }
    }
}
