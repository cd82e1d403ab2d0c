//! What the diagnosis assumes of each recorded channel's sensor before the data speak
//! (docs/guide/diagnose.md, "1. Calibration first"; the recording's sensor comments:
//! docs/reference/formats.md, "Recording"). A sensor's gain and delay are nuisances of the
//! measurement, never a place for the model's structural error, so each gets the range its kind of
//! sensor really has:
//!
//! - an accelerometer (`body_accel`, `wheel_accel`): gain within ±10 % ([`ACCELEROMETER_GAIN`]);
//! - a travel sensor (`susp_travel`): gain within ±5 % ([`TRAVEL_GAIN`]);
//! - a position encoder (`body_pos`, `wheel_pos`): gain fixed at 1 (an encoder counts) and delay
//!   fixed at 0 (it is read on the clock of the road's encoder, with no analogue filter before
//!   it: a delay fitted there would only take up the model's own error in phase, a lagging
//!   actuator's say, which the model alone in an FMU then lacks);
//! - the road (`road_height`) is the reference the others are measured against: gain 1, delay 0;
//! - every other channel: a delay of at most [`DELAY_SAMPLES`] samples against the road.
//!
//! `--sensor-gain CHANNEL=free|fixed|TOL` and `--sensor-delay CHANNEL=free|fixed|SAMPLES` (both
//! repeatable) override a channel's prior; `free` is the wide range of a sensor the engineer knows
//! nothing about ([`FREE_GAIN`], [`FREE_DELAY_S`]).

use super::error::DiagnosisError;
use super::fit::{Spec, Target, Transform};
use super::recording::{Channel, Recording};

/// An accelerometer's gain is within this share of 1.
pub const ACCELEROMETER_GAIN: f64 = 0.10;
/// A travel sensor's gain is within this share of 1.
pub const TRAVEL_GAIN: f64 = 0.05;
/// A channel's delay against the road is at most this many samples.
pub const DELAY_SAMPLES: f64 = 3.0;
/// A freed gain lies in this range.
pub const FREE_GAIN: [f64; 2] = [0.5, 2.0];
/// A freed delay is within this many seconds either way.
pub const FREE_DELAY_S: f64 = 0.05;

/// The prior of a channel's gain.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum GainPrior {
    /// Exactly 1: not estimated.
    Fixed,
    /// Within this share of 1 (0.1: from 0.9 to 1.1).
    Within(f64),
    /// Anywhere in [`FREE_GAIN`].
    Free,
}

/// The prior of a channel's delay against the road.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum DelayPrior {
    /// Exactly 0: not estimated.
    Fixed,
    /// Within this many samples either way.
    Samples(f64),
    /// Within [`FREE_DELAY_S`] either way.
    Free,
}

/// A channel's sensor prior.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SensorPrior {
    pub gain: GainPrior,
    pub delay: DelayPrior,
    /// The delay the prior's range is centred on \[s\]: 0, or the delay measured without a model
    /// (a band-limited acceleration against its encoder, [`super::bandwidth`]).
    pub delay_centre_s: f64,
}

impl SensorPrior {
    /// The prior of a sensor of `c`'s kind (module documentation).
    pub fn of_kind(c: Channel) -> Self {
        let (gain, delay) = match c {
            Channel::BodyAccel | Channel::WheelAccel => (
                GainPrior::Within(ACCELEROMETER_GAIN),
                DelayPrior::Samples(DELAY_SAMPLES),
            ),
            Channel::SuspTravel => (
                GainPrior::Within(TRAVEL_GAIN),
                DelayPrior::Samples(DELAY_SAMPLES),
            ),
            Channel::BodyPos | Channel::WheelPos => (GainPrior::Fixed, DelayPrior::Fixed),
        };
        Self {
            gain,
            delay,
            delay_centre_s: 0.0,
        }
    }

    /// The prior in words, for the report.
    pub fn describe(&self, rate_hz: f64) -> String {
        let gain = match self.gain {
            GainPrior::Fixed => "gain fixed at 1".to_string(),
            GainPrior::Within(tol) => format!("gain within ±{:.0} %", 100.0 * tol),
            GainPrior::Free => format!("gain free in [{}, {}]", FREE_GAIN[0], FREE_GAIN[1]),
        };
        let delay = match self.delay {
            DelayPrior::Fixed => "delay fixed at 0".to_string(),
            DelayPrior::Samples(n) if self.delay_centre_s != 0.0 => format!(
                "delay within ±{n} samples of the {:.2} ms measured against its encoder",
                1e3 * self.delay_centre_s
            ),
            DelayPrior::Samples(n) => {
                format!("delay within ±{n} samples (±{:.1} ms)", 1e3 * n / rate_hz)
            }
            DelayPrior::Free => format!("delay free within ±{:.0} ms", 1e3 * FREE_DELAY_S),
        };
        format!("{gain}, {delay}")
    }

    /// The free variables of channel `i`'s sensor under this prior, at a recording of `rate_hz`.
    pub fn specs(&self, i: usize, rate_hz: f64) -> Vec<Spec> {
        let mut specs = Vec::new();
        let gain = match self.gain {
            GainPrior::Fixed => None,
            GainPrior::Within(tol) => Some([1.0 - tol, 1.0 + tol]),
            GainPrior::Free => Some(FREE_GAIN),
        };
        if let Some([lower, upper]) = gain {
            specs.push(Spec {
                target: Target::Gain(i),
                initial: 1.0,
                lower,
                upper,
                transform: Transform::Linear(0.1),
                prior: None,
            });
        }
        let delay = match self.delay {
            DelayPrior::Fixed => None,
            DelayPrior::Samples(n) => Some(n / rate_hz),
            DelayPrior::Free => Some(FREE_DELAY_S),
        };
        if let Some(span) = delay {
            let centre = if matches!(self.delay, DelayPrior::Samples(_)) {
                self.delay_centre_s
            } else {
                0.0
            };
            specs.push(Spec {
                target: Target::Delay(i),
                initial: centre,
                lower: centre - span,
                upper: centre + span,
                transform: Transform::Linear(0.005),
                prior: None,
            });
        }
        specs
    }
}

/// The engineer's per-channel overrides of the priors (`--sensor-gain`, `--sensor-delay`), and
/// the delays the diagnosis measured without a model, which centre a channel's delay range.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Overrides {
    pub gain: Vec<(Channel, GainPrior)>,
    pub delay: Vec<(Channel, DelayPrior)>,
    pub measured_delay: Vec<(Channel, f64)>,
}

fn channel_named(name: &str, option: &str, arg: &str) -> Result<Channel, String> {
    Channel::ALL
        .iter()
        .copied()
        .find(|c| c.name() == name)
        .ok_or_else(|| {
            format!(
                "{option} {arg}: unknown channel '{name}' (one of {}; road_height is the reference, its gain is 1)",
                Channel::ALL.map(|c| c.name()).join(", ")
            )
        })
}

fn split_option<'a>(arg: &'a str, option: &str) -> Result<(&'a str, &'a str), String> {
    arg.split_once('=')
        .map(|(c, v)| (c.trim(), v.trim()))
        .ok_or_else(|| format!("{option} {arg}: expected CHANNEL=VALUE (e.g. body_pos=free)"))
}

/// `--sensor-gain CHANNEL=free|fixed|TOL`: TOL is the share of 1 the gain may move (0.05 or 5%).
pub fn parse_gain(arg: &str) -> Result<(Channel, GainPrior), String> {
    const OPTION: &str = "--sensor-gain";
    let (name, value) = split_option(arg, OPTION)?;
    let channel = channel_named(name, OPTION, arg)?;
    let prior = match value {
        "free" => GainPrior::Free,
        "fixed" => GainPrior::Fixed,
        v => {
            let (number, scale) = match v.strip_suffix('%') {
                Some(n) => (n.trim(), 0.01),
                None => (v, 1.0),
            };
            let tol = number.parse::<f64>().ok().map(|t| t * scale);
            match tol {
                Some(t) if t.is_finite() && t > 0.0 && t < 0.5 => GainPrior::Within(t),
                _ => {
                    return Err(format!(
                        "{OPTION} {arg}: '{v}' is not free, fixed or a tolerance between 0 and 0.5 (e.g. 0.05 or 5%)"
                    ))
                }
            }
        }
    };
    Ok((channel, prior))
}

/// `--sensor-delay CHANNEL=free|fixed|SAMPLES`.
pub fn parse_delay(arg: &str) -> Result<(Channel, DelayPrior), String> {
    const OPTION: &str = "--sensor-delay";
    let (name, value) = split_option(arg, OPTION)?;
    let channel = channel_named(name, OPTION, arg)?;
    let prior = match value {
        "free" => DelayPrior::Free,
        "fixed" => DelayPrior::Fixed,
        v => match v.parse::<f64>() {
            Ok(n) if n.is_finite() && n > 0.0 && n <= 100.0 => DelayPrior::Samples(n),
            _ => {
                return Err(format!(
                "{OPTION} {arg}: '{v}' is not free, fixed or a number of samples between 0 and 100"
            ))
            }
        },
    };
    Ok((channel, prior))
}

/// The prior of every channel of `rec`, in its order: the kind's, unless overridden. An
/// override for a channel the recording does not have is an error.
pub fn priors(rec: &Recording, overrides: &Overrides) -> Result<Vec<SensorPrior>, DiagnosisError> {
    let missing = |option: &str, c: Channel| {
        DiagnosisError::Input(format!(
            "{option} {}: {} has no such channel (it records {})",
            c.name(),
            rec.file,
            rec.names().join(", ")
        ))
    };
    for (c, _) in &overrides.gain {
        rec.index(*c).ok_or_else(|| missing("--sensor-gain", *c))?;
    }
    for (c, _) in &overrides.delay {
        rec.index(*c).ok_or_else(|| missing("--sensor-delay", *c))?;
    }
    Ok(rec
        .channels
        .iter()
        .map(|(c, _)| {
            let mut prior = SensorPrior::of_kind(*c);
            if let Some((_, g)) = overrides.gain.iter().rev().find(|(k, _)| k == c) {
                prior.gain = *g;
            }
            if let Some((_, d)) = overrides.delay.iter().rev().find(|(k, _)| k == c) {
                prior.delay = *d;
            }
            if let Some((_, d)) = overrides.measured_delay.iter().find(|(k, _)| k == c) {
                prior.delay_centre_s = *d;
            }
            prior
        })
        .collect())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn kinds_get_their_ranges_and_options_parse() {
        let bounds = |p: SensorPrior| -> Vec<(String, f64, f64)> {
            p.specs(0, 200.0)
                .iter()
                .map(|s| (format!("{:?}", s.target), s.lower, s.upper))
                .collect()
        };
        let accel = bounds(SensorPrior::of_kind(Channel::BodyAccel));
        assert_eq!(accel.len(), 2);
        assert!((accel[0].1 - 0.9).abs() < 1e-12 && (accel[0].2 - 1.1).abs() < 1e-12);
        assert!((accel[1].2 - 0.015).abs() < 1e-12, "{accel:?}");
        let travel = bounds(SensorPrior::of_kind(Channel::SuspTravel));
        assert!((travel[0].1 - 0.95).abs() < 1e-12 && (travel[0].2 - 1.05).abs() < 1e-12);
        // An encoder's gain and delay are not estimated (it counts, on the road's clock); a
        // delay named on the command line is.
        assert!(bounds(SensorPrior::of_kind(Channel::WheelPos)).is_empty());
        let freed = SensorPrior {
            delay: DelayPrior::Samples(2.0),
            ..SensorPrior::of_kind(Channel::BodyPos)
        };
        let encoder = bounds(freed);
        assert_eq!(encoder.len(), 1);
        assert!(
            encoder[0].0.starts_with("Delay") && (encoder[0].2 - 0.01).abs() < 1e-12,
            "{encoder:?}"
        );
        assert_eq!(
            parse_gain("body_pos=free").unwrap(),
            (Channel::BodyPos, GainPrior::Free)
        );
        assert_eq!(
            parse_gain("wheel_accel=2%").unwrap(),
            (Channel::WheelAccel, GainPrior::Within(0.02))
        );
        assert_eq!(
            parse_delay("susp_travel=fixed").unwrap(),
            (Channel::SuspTravel, DelayPrior::Fixed)
        );
        for bad in ["body_pos", "road=free", "body_accel=0.7", "body_accel=lots"] {
            let e = parse_gain(bad).unwrap_err();
            assert!(e.starts_with("--sensor-gain") && e.contains(bad), "{e}");
        }
        assert!(parse_delay("body_accel=-1").is_err());
    }

    #[test]
    fn overrides_apply_to_their_channel_the_last_one_winning() {
        use crate::diagnosis::synthetic::Setup;
        let rec = Setup::car(crate::model::Params::plausible(), 20.0, 100.0, 0.02, 5).record();
        let overrides = Overrides {
            gain: vec![
                (Channel::WheelAccel, GainPrior::Free),
                (Channel::BodyAccel, GainPrior::Within(0.02)),
                (Channel::WheelAccel, GainPrior::Fixed),
            ],
            delay: vec![
                (Channel::SuspTravel, DelayPrior::Samples(5.0)),
                (Channel::SuspTravel, DelayPrior::Fixed),
            ],
            measured_delay: vec![(Channel::BodyAccel, 0.004)],
        };
        let p = priors(&rec, &overrides).unwrap();
        let names = rec.names();
        let of = |c: &str| p[names.iter().position(|n| *n == c).unwrap()];
        assert_eq!(of("body_accel").gain, GainPrior::Within(0.02));
        assert_eq!(of("wheel_accel").gain, GainPrior::Fixed);
        assert_eq!(of("susp_travel").delay, DelayPrior::Fixed);
        // The others keep their kind's; a measured delay centres the channel's range.
        assert_eq!(of("susp_travel").gain, GainPrior::Within(TRAVEL_GAIN));
        assert_eq!(of("body_accel").delay, DelayPrior::Samples(DELAY_SAMPLES));
        assert_eq!(of("body_accel").delay_centre_s, 0.004);
        let body = of("body_accel").specs(0, rec.rate_hz);
        assert!((body[1].initial - 0.004).abs() < 1e-15 && (body[1].upper - 0.034).abs() < 1e-12);
        // A fixed gain and a fixed delay are not estimated at all.
        assert_eq!(of("wheel_accel").specs(1, rec.rate_hz).len(), 1);
        assert_eq!(of("susp_travel").specs(2, rec.rate_hz).len(), 1);
        // A channel the recording does not have is refused, naming it and what the file has.
        for bad in [
            Overrides {
                gain: vec![(Channel::BodyPos, GainPrior::Free)],
                ..Overrides::default()
            },
            Overrides {
                delay: vec![(Channel::WheelPos, DelayPrior::Fixed)],
                ..Overrides::default()
            },
        ] {
            let e = priors(&rec, &bad).unwrap_err().to_string();
            assert!(
                e.contains("has no such channel") && e.contains("body_accel, wheel_accel"),
                "{e}"
            );
            assert!(e.contains("body_pos") || e.contains("wheel_pos"), "{e}");
        }
    }
}
