//! What the subcommands share on the way in: the model and Jacobian-method options, slope
//! defaults and checks, and comma-separated number lists.

use anyhow::{bail, Result};
use clap::ValueEnum;
use footfall_model::poincare::JacobianMethod;
use footfall_model::terrain::MAX_SLOPE;
use footfall_model::ModelKind;

/// The walking models.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum ModelArg {
    /// Nonlinear inverted pendulum (point mass, massless legs, foot placement only)
    Nip,
    /// Compass gait walker (hip torque, two toe impulses)
    Cgw,
    /// 5-link biped (hip and knee torques)
    #[value(alias = "5-link")]
    FiveLink,
}

impl From<ModelArg> for ModelKind {
    fn from(m: ModelArg) -> ModelKind {
        match m {
            ModelArg::Nip => ModelKind::Nip,
            ModelArg::Cgw => ModelKind::Cgw,
            ModelArg::FiveLink => ModelKind::FiveLink,
        }
    }
}

/// How to compute A and B.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum MethodArg {
    /// Forward sensitivities and the impact-time gradient, from one integration
    Analytic,
    /// Forward differences (P(x + h e_j) - P(x)) / h
    Forward,
    /// Central differences (P(x + h e_j) - P(x - h e_j)) / 2h
    Central,
}

impl From<MethodArg> for JacobianMethod {
    fn from(m: MethodArg) -> JacobianMethod {
        match m {
            MethodArg::Analytic => JacobianMethod::Analytic,
            MethodArg::Forward => JacobianMethod::Forward,
            MethodArg::Central => JacobianMethod::Central,
        }
    }
}

/// The slope the NIP uses when none is given: it has no gait on level ground. 3° in rad.
pub const NIP_DEFAULT_SLOPE: f64 = 0.052_359_877_559_829_89;

/// The slope to use, and a note to print when it was defaulted to something that is not flat.
pub fn resolve_slope(kind: ModelKind, slope: Option<f64>) -> Result<(f64, Option<String>)> {
    let (slope, note) = match (slope, kind) {
        (Some(s), _) => (s, None),
        (None, ModelKind::Nip) => (
            NIP_DEFAULT_SLOPE,
            Some(format!(
                "no --slope given: the NIP has no flat-ground gait, using a {:.2}° ({NIP_DEFAULT_SLOPE:.5} rad) downhill slope",
                NIP_DEFAULT_SLOPE.to_degrees()
            )),
        ),
        (None, _) => (0.0, None),
    };
    check_slope(slope)?;
    Ok((slope, note))
}

/// Reject slopes that are not finite or steeper than the terrain allows (probably degrees).
pub fn check_slope(slope: f64) -> Result<()> {
    if !slope.is_finite() {
        bail!("--slope must be a finite number of radians, got {slope}");
    }
    if slope.abs() >= MAX_SLOPE {
        bail!(
            "--slope {slope} rad is steeper than the {MAX_SLOPE} rad the terrain allows; the slope is in \
             radians (did you mean {:.5} rad = {slope}°?)",
            slope.to_radians()
        );
    }
    Ok(())
}

/// Parse a comma-separated list of numbers given to `option`, naming the bad token on failure.
pub fn parse_values(option: &str, text: &str) -> Result<Vec<f64>> {
    let tokens: Vec<&str> = text.split(',').map(str::trim).collect();
    let count = tokens.len();
    let mut out = Vec::with_capacity(count);
    for (i, tok) in tokens.iter().enumerate() {
        if tok.is_empty() {
            bail!("{option}: value {} of {count} is empty in `{text}` (expected comma-separated numbers)", i + 1);
        }
        match tok.parse::<f64>() {
            Ok(v) if v.is_finite() => out.push(v),
            Ok(_) => bail!(
                "{option}: value {} of {count}, `{tok}`, is not finite",
                i + 1
            ),
            Err(_) => bail!(
                "{option}: value {} of {count}, `{tok}`, is not a number",
                i + 1
            ),
        }
    }
    Ok(out)
}

/// Check that `option` got one value per name.
pub fn check_len(option: &str, names: &[&str], values: &[f64]) -> Result<()> {
    if values.len() != names.len() {
        bail!(
            "{option} needs {} values ({}), got {}",
            names.len(),
            names.join(", "),
            values.len()
        );
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parses_lists_and_names_bad_tokens() {
        assert_eq!(
            parse_values("--state", "0, 0.5,-1.2,1e-3").unwrap(),
            vec![0.0, 0.5, -1.2, 1e-3]
        );
        let e = parse_values("--state", "0,abc,1").unwrap_err().to_string();
        assert!(
            e.contains("--state") && e.contains("`abc`") && e.contains("value 2 of 3"),
            "{e}"
        );
        let e = parse_values("--control", "1,,2").unwrap_err().to_string();
        assert!(e.contains("--control") && e.contains("empty"), "{e}");
        assert!(parse_values("--state", "nan").is_err());
        assert!(parse_values("--state", "inf").is_err());
    }

    #[test]
    fn length_errors_name_the_expected_values() {
        let names = ["x_stance", "step", "dtheta1", "dtheta2"];
        assert!(check_len("--state", &names, &[0.0; 4]).is_ok());
        let e = check_len("--state", &names, &[0.0; 3])
            .unwrap_err()
            .to_string();
        assert_eq!(
            e,
            "--state needs 4 values (x_stance, step, dtheta1, dtheta2), got 3"
        );
    }

    #[test]
    fn slope_defaults_and_checks() {
        let (s, note) = resolve_slope(ModelKind::Nip, None).unwrap();
        assert!((s - 3f64.to_radians()).abs() < 1e-15);
        assert!(note.unwrap().contains("slope"));
        assert_eq!(resolve_slope(ModelKind::Cgw, None).unwrap(), (0.0, None));
        assert_eq!(
            resolve_slope(ModelKind::FiveLink, None).unwrap(),
            (0.0, None)
        );
        assert_eq!(
            resolve_slope(ModelKind::Nip, Some(0.0)).unwrap(),
            (0.0, None)
        );
        let e = resolve_slope(ModelKind::Cgw, Some(3.0))
            .unwrap_err()
            .to_string();
        assert!(e.contains("radians"), "{e}");
        assert!(check_slope(f64::NAN).is_err());
        assert!(check_slope(-0.1).is_ok());
    }
}

/// The 5-link's physical robot: which actuators its joints have and how Table 7.2's inertias
/// are read. The simulated robot, its controller and the planner are all built from it.
#[derive(Debug, Clone, Copy, clap::Args)]
pub struct FiveLinkArgs {
    /// The 5-link's joint actuators: `thesis` (HEBI X5-4 hips, X8-3 knees: 7 N·m peak, 3.35 and
    /// 8.80 rad/s top speed, a linear speed-torque curve) or `ideal` (unlimited torque and
    /// speed). The CGW ignores it.
    #[arg(long, value_name = "thesis|ideal", default_value = "ideal")]
    pub actuators: footfall_model::actuator::ActuatorChoice,
    /// How the 5-link's link inertias are read: `table` (Table 7.2's j_i as printed) or `bars`
    /// (each link a uniform bar of its mass and length: the table's cannot be link inertias,
    /// see docs). The CGW ignores it.
    #[arg(long, value_name = "table|bars", default_value = "table")]
    pub inertia: footfall_model::actuator::InertiaReading,
}

impl FiveLinkArgs {
    pub fn spec(&self) -> footfall_model::actuator::FiveLinkSpec {
        footfall_model::actuator::FiveLinkSpec {
            actuators: self.actuators,
            inertia: self.inertia,
        }
    }
}
