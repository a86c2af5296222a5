//! The sim node's configuration file: the odometry section defaults to no error, takes the
//! magnitudes it names, and refuses a key it does not know.

use footfall_bridge::sim_node::{OdometryErrorConfig, SimConfig};

#[test]
fn the_odometry_section_defaults_to_zero_and_refuses_unknown_keys() {
    let cfg: SimConfig = json5::from_str("{ model: 'five-link' }").expect("no odometry section");
    assert!(cfg.odometry.is_zero());
    let cfg: SimConfig =
        json5::from_str("{ odometry: { slip_mean_fraction: -0.02, gyro_bias_rad_s: 0.005 } }")
            .expect("a partial odometry section");
    assert_eq!(
        cfg.odometry,
        OdometryErrorConfig {
            slip_mean_fraction: -0.02,
            gyro_bias_rad_s: 0.005,
            ..OdometryErrorConfig::default()
        }
    );
    let err = json5::from_str::<SimConfig>("{ odometry: { slip_fraction: -0.02 } }")
        .expect_err("an unknown key");
    assert!(err.to_string().contains("slip_fraction"), "{err}");
}
