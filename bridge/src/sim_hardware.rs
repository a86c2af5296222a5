//! The simulated robot as hardware: the `sim` crate's ground-truth physics and sensors behind
//! the same [`Hardware`] interface as the HEBI modules, so the loop that runs on the robot can
//! run over the simulation. Read, controller, command, one control period of physics: the
//! same order as [`footfall_sim::SimRobot::tick`], so both walk the same walk (a test checks
//! it touchdown for touchdown).

use std::time::Duration;

use footfall_controller::{Measurement, Touchdown};
use footfall_model::PositionLoops;
use footfall_model::Walker;
use footfall_sim::{
    measure_into, odometry_seed, step_length, Advance, OdometryError, OdometryErrorConfig,
    PushSchedule, SensorNoise, World,
};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

use crate::hardware::{Event, Hardware, HardwareError};

/// The true world, its sensors, and the outcome of the last control period.
pub struct SimHardware {
    world: World,
    noise: SensorNoise,
    rng: ChaCha8Rng,
    dt: f64,
    last: Advance,
    /// Why the impact map failed at the last touchdown, if it did.
    impact_error: Option<String>,
    /// Pushes sorted by time: [time s, horizontal impulse at the hip N s].
    pushes: PushSchedule,
    odometry: OdometryError,
    seed: u64,
}

impl SimHardware {
    /// `world` read through sensors with `noise` (a ChaCha8 stream seeded with `seed`, as the
    /// sim's), advanced `dt` seconds per command.
    pub fn new(world: World, noise: SensorNoise, seed: u64, dt: f64) -> SimHardware {
        let k = world.walker().chain().dynamic_dof();
        SimHardware {
            odometry: OdometryError::new(OdometryErrorConfig::default(), k, odometry_seed(seed)),
            seed,
            world,
            noise,
            rng: ChaCha8Rng::seed_from_u64(seed),
            dt,
            last: Advance::Ran,
            impact_error: None,
            pushes: PushSchedule::default(),
        }
    }

    /// Schedule pushes: [time s, horizontal impulse at the hip N s] (see [`World::push`]),
    /// applied at the first reading at or after their time, before the sensors (as
    /// [`footfall_sim::SimRobot::with_pushes`]).
    pub fn with_pushes(mut self, pushes: &[[f64; 2]]) -> SimHardware {
        self.pushes = PushSchedule::new(pushes);
        self
    }

    /// Odometry errors of `cfg` (slip at touchdown, encoder and gyro biases), drawn as
    /// [`footfall_sim::SimRobot::with_odometry_error`] draws them.
    pub fn with_odometry_error(mut self, cfg: OdometryErrorConfig) -> SimHardware {
        let k = self.world.walker().chain().dynamic_dof();
        self.odometry = OdometryError::new(cfg, k, odometry_seed(self.seed));
        self
    }

    pub fn world(&self) -> &World {
        &self.world
    }

    /// What the last control period of physics ended with.
    pub fn last_advance(&self) -> &Advance {
        &self.last
    }

    /// Why the impact map failed at the last touchdown (the walk then ends), if it did.
    pub fn impact_error(&self) -> Option<&str> {
        self.impact_error.as_deref()
    }
}

impl Hardware for SimHardware {
    /// Never waits: the simulation is as fast as its physics.
    fn read(
        &mut self,
        _timeout: Duration,
        m: &mut Measurement,
    ) -> Result<Option<Event>, HardwareError> {
        let event = match self.last {
            Advance::Ran => {
                self.pushes.apply_due(&mut self.world);
                Event::Tick
            }
            Advance::Touchdown { .. } => Event::Touchdown,
            Advance::Stood { t } => {
                return Err(HardwareError::Ended(format!(
                    "the walker stands (since t = {t:.3} s)"
                )))
            }
            Advance::Fell(f) => return Err(HardwareError::Ended(format!("the walker fell: {f}"))),
        };
        measure_into(&self.world, &self.noise, &mut self.rng, m);
        self.odometry.bias(m);
        Ok(Some(event))
    }

    fn touchdown(&mut self, touchdown: &Touchdown) -> Result<(), HardwareError> {
        let slip = self.odometry.slip(step_length(&self.world));
        if let Err(e) = self.world.apply_impact_slipping(&touchdown.u, slip) {
            self.impact_error = Some(e.to_string());
            return Err(HardwareError::Ended(format!("the impact map: {e}")));
        }
        self.last = Advance::Ran;
        Ok(())
    }

    /// The simulated joints take the whole force: their position loops are the model's law,
    /// which `force` holds.
    fn send(&mut self, force: &[f64], _loops: &PositionLoops) -> Result<bool, HardwareError> {
        self.last = self.world.advance(self.dt, force);
        Ok(false)
    }

    fn stop(&mut self) -> Result<(), HardwareError> {
        Ok(())
    }
}
