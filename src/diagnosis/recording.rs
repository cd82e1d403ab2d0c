//! Recordings (docs/reference/formats.md, "Recording"): `# key: value` comment lines, one
//! header row, then numbers. Required columns `time`, `road_height` and a body channel
//! (`body_accel`, or `body_pos` for a rig with position encoders only); optional measured
//! channels `wheel_accel`, `susp_travel`, `body_pos`, `wheel_pos` and the input `actuator_force`.
//! Every error is one line naming the file, the line and the column.

use std::path::Path;

use super::error::DiagnosisError;
use crate::timeseries::{self, Sampling};

/// Lowest accepted sampling rate \[Hz\].
pub const MIN_RATE_HZ: f64 = 50.0;
/// Shortest accepted recording \[s\].
pub const MIN_DURATION_S: f64 = 20.0;

/// A measured output channel of the recording, named as in diagnosis.md and model.md.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Channel {
    BodyAccel,
    WheelAccel,
    SuspTravel,
    BodyPos,
    WheelPos,
}

impl Channel {
    /// Every channel, in the order they are reported.
    pub const ALL: [Channel; 5] = [
        Channel::BodyAccel,
        Channel::WheelAccel,
        Channel::SuspTravel,
        Channel::BodyPos,
        Channel::WheelPos,
    ];

    pub fn name(self) -> &'static str {
        match self {
            Channel::BodyAccel => "body_accel",
            Channel::WheelAccel => "wheel_accel",
            Channel::SuspTravel => "susp_travel",
            Channel::BodyPos => "body_pos",
            Channel::WheelPos => "wheel_pos",
        }
    }

    /// Acceleration channels carry a sensor bias that is removed (diagnosis.md).
    pub fn is_acceleration(self) -> bool {
        matches!(self, Channel::BodyAccel | Channel::WheelAccel)
    }

    /// The unit of the channel, for the report.
    pub fn unit(self) -> &'static str {
        if self.is_acceleration() {
            "m/s²"
        } else {
            "m"
        }
    }
}

/// Where an acceleration the restoring-force analysis needs comes from.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum AccelSource {
    /// The recorded acceleration channel (index into `channels`).
    Measured(usize),
    /// Derived from the recorded position channel (index into `channels`) with the stated
    /// filter ([`super::signal::derivation_description`]).
    Derived(usize),
}

/// A validated recording: uniform time axis, the road, the actuator force and the measured
/// channels (in [`Channel::ALL`] order; a body channel, `body_accel` or `body_pos`, always).
#[derive(Debug, Clone, PartialEq)]
pub struct Recording {
    /// The file as given on the command line (for messages and diagnosis.json).
    pub file: String,
    /// `# key: value` metadata, in file order.
    pub metadata: Vec<(String, String)>,
    pub time: Vec<f64>,
    pub road_height: Vec<f64>,
    /// `actuator_force`, zeros if the column is absent.
    pub actuator_force: Vec<f64>,
    /// The file has an `actuator_force` column that is not all zeros.
    pub has_actuator: bool,
    /// Measured output channels present in the file, in [`Channel::ALL`] order.
    pub channels: Vec<(Channel, Vec<f64>)>,
    /// Per channel, where it is judged and its sensor's response when its bandwidth is narrower
    /// than the recording's ([`super::bandwidth`]); `None` for a channel of the recording's band.
    pub bands: Vec<Option<Band>>,
    /// Where a band-limited channel's filter restarts (the first validation sample when the
    /// validation segment is this recording's end): neither side's filter sees the other's
    /// samples.
    pub filter_restart: Option<usize>,
    /// Sampling rate \[Hz\] from the nominal interval.
    pub rate_hz: f64,
}

impl Recording {
    pub fn len(&self) -> usize {
        self.time.len()
    }

    pub fn is_empty(&self) -> bool {
        self.time.is_empty()
    }

    /// Nominal sampling interval \[s\].
    pub fn dt(&self) -> f64 {
        1.0 / self.rate_hz
    }

    pub fn channel(&self, c: Channel) -> Option<&[f64]> {
        self.channels
            .iter()
            .find(|(k, _)| *k == c)
            .map(|(_, v)| v.as_slice())
    }

    pub fn duration(&self) -> f64 {
        self.time[self.len() - 1] - self.time[0]
    }

    pub fn index(&self, c: Channel) -> Option<usize> {
        self.channels.iter().position(|(k, _)| *k == c)
    }

    /// Index of the body channel: `body_accel` if recorded, else `body_pos`.
    pub fn body(&self) -> usize {
        self.index(Channel::BodyAccel)
            .or_else(|| self.index(Channel::BodyPos))
            .expect("a recording has a body channel")
    }

    /// The body channel's kind.
    pub fn body_channel(&self) -> Channel {
        self.channels[self.body()].0
    }

    /// Where the body (`BodyAccel`) or wheel (`WheelAccel`) acceleration comes from: the
    /// recorded acceleration, else derived from the recorded position of the same mass.
    pub fn acceleration(&self, c: Channel) -> Option<AccelSource> {
        let position = match c {
            Channel::BodyAccel => Channel::BodyPos,
            Channel::WheelAccel => Channel::WheelPos,
            _ => return None,
        };
        self.index(c)
            .map(AccelSource::Measured)
            .or_else(|| self.index(position).map(AccelSource::Derived))
    }

    /// The names of the recorded channels, in order.
    pub fn names(&self) -> Vec<&'static str> {
        self.channels.iter().map(|(c, _)| c.name()).collect()
    }

    /// The recording as the diagnosis judges it: each channel of `limits` low-passed to its
    /// trusted band ([`super::signal::trusted_band`]), where every prediction of it is low-passed
    /// alike.
    /// `restart`: the first validation sample when the validation segment is this recording's
    /// end (the filter then restarts there).
    pub fn band_limited(&self, limits: &[BandLimit], restart: Option<usize>) -> Self {
        let mut out = self.clone();
        out.filter_restart = restart;
        for l in limits {
            if let Some(i) = out.index(l.channel) {
                out.bands[i] = Some(l.band.clone());
                out.channels[i].1 = out.judged(i, &self.channels[i].1, false);
            }
        }
        out
    }

    /// The frequency below which channel `i` is judged, if it is band-limited.
    pub fn trusted_hz(&self, i: usize) -> Option<f64> {
        self.bands[i].as_ref().map(|b| b.trusted_hz)
    }

    /// Channel `i`'s samples `x` (the recorded ones, or with `prediction` a model's prediction
    /// of them, from the first sample) as the diagnosis judges them: a prediction through the
    /// sensor's response, both in the channel's trusted band, the filters restarting at
    /// [`Recording::filter_restart`]. Unchanged for a channel of the recording's band.
    pub fn judged(&self, i: usize, x: &[f64], prediction: bool) -> Vec<f64> {
        let Some(band) = &self.bands[i] else {
            return x.to_vec();
        };
        let fs = self.rate_hz;
        let judge = |x: &[f64]| {
            let seen = if prediction {
                super::signal::apply_response(x, fs, &band.response)
            } else {
                x.to_vec()
            };
            super::signal::trusted_band(&seen, band.trusted_hz, fs)
        };
        match self.filter_restart {
            Some(b) if b > 8 && b + 8 < x.len() => {
                let mut out = judge(&x[..b]);
                out.extend(judge(&x[b..]));
                out
            }
            _ => judge(x),
        }
    }
}

/// Reads and validates a recording file.
pub fn read(path: &Path) -> Result<Recording, DiagnosisError> {
    let text = timeseries::read_text(path).map_err(|e| DiagnosisError::Input(e.0))?;
    parse(&text, &path.display().to_string())
}

/// [`read`] on text in memory; `origin` names the file in errors. The columns come through the
/// project's one reader ([`timeseries::parse_table`]: finite numbers, uniform time); the rate and
/// the length are the contract's own limits.
pub fn parse(text: &str, origin: &str) -> Result<Recording, DiagnosisError> {
    let optional: Vec<&str> = std::iter::once("actuator_force")
        .chain(Channel::ALL.iter().map(|c| c.name()))
        .collect();
    // The body channel is checked on the header first, so it is named before any row.
    let (header_line, header) = text
        .strip_prefix('\u{feff}')
        .unwrap_or(text)
        .lines()
        .enumerate()
        .find(|(_, l)| !l.trim_start().starts_with('#'))
        .map_or((1, ""), |(i, l)| (i + 1, l));
    let names: Vec<&str> = header.split(',').map(|h| h.trim()).collect();
    if !names.contains(&"body_accel") && !names.contains(&"body_pos") {
        return Err(DiagnosisError::Input(format!(
            "{origin}:{header_line}: missing column 'body_accel' (or 'body_pos' for a rig with position encoders only)"
        )));
    }
    let table =
        timeseries::parse_table(text, origin, &["road_height"], &optional, Sampling::Uniform)
            .map_err(|e| DiagnosisError::Input(e.0))?;
    let err = |line: u64, message: String| {
        DiagnosisError::Input(format!("{origin}:{line}: column 'time': {message}"))
    };
    let (n, time) = (table.time.len(), &table.time);
    if table.rate_hz < MIN_RATE_HZ * (1.0 - 1e-9) {
        return Err(err(
            table.lines[1],
            format!(
                "sampling rate {:.3} Hz is below the minimum {MIN_RATE_HZ} Hz",
                table.rate_hz
            ),
        ));
    }
    let duration = time[n - 1] - time[0];
    if duration < MIN_DURATION_S - 0.5 / table.rate_hz {
        return Err(err(
            table.lines[n - 1],
            format!("recording too short: {duration:.3} s, at least {MIN_DURATION_S} s needed"),
        ));
    }
    let road_height = table.required.into_iter().next().unwrap();
    let mut optional = table.optional.into_iter();
    let actuator = optional.next().flatten();
    let has_actuator = actuator
        .as_ref()
        .is_some_and(|f| f.iter().any(|v| *v != 0.0));
    let actuator_force = actuator.unwrap_or_else(|| vec![0.0; n]);
    let channels: Vec<(Channel, Vec<f64>)> = Channel::ALL
        .iter()
        .zip(optional)
        .filter_map(|(&c, values)| values.map(|v| (c, v)))
        .collect();
    Ok(Recording {
        bands: vec![None; channels.len()],
        filter_restart: None,
        file: origin.to_string(),
        metadata: table.comments,
        time: table.time,
        road_height,
        actuator_force,
        has_actuator,
        channels,
        rate_hz: table.rate_hz,
    })
}

/// How a band-limited channel is judged.
#[derive(Debug, Clone, PartialEq)]
pub struct Band {
    /// Below this frequency only \[Hz\]: [`TRUSTED_SHARE`](super::bandwidth::TRUSTED_SHARE) of the bandwidth.
    pub trusted_hz: f64,
    /// The sensor's response: (frequency \[Hz\], gain, phase \[rad\]) points, ascending, that every
    /// prediction of the channel passes (a pure delay is the sensor's delay nuisance).
    pub response: Vec<(f64, f64, f64)>,
}

/// A band-limited channel.
#[derive(Debug, Clone, PartialEq)]
pub struct BandLimit {
    /// The channel (its kind: the same on the validation recording).
    pub channel: Channel,
    /// Where its amplitude ratio drops to [`DROPPED`](super::bandwidth::DROPPED) \[Hz\].
    pub bandwidth_hz: f64,
    pub band: Band,
    /// Its delay against the position it was compared with \[s\], when measured so.
    pub delay_s: Option<f64>,
    /// How the bandwidth was found, in words.
    pub how: String,
}

#[cfg(test)]
mod tests {
    use super::*;

    fn rows(n: usize, rate: f64) -> String {
        let mut s = String::from("# speed_mps: 30\ntime,road_height,body_accel,wheel_accel,x\n");
        for k in 0..n {
            s.push_str(&format!("{},0.001,0.1,0.2,9\n", k as f64 / rate));
        }
        s
    }

    fn error(text: &str) -> String {
        parse(text, "r.csv").unwrap_err().to_string()
    }

    #[test]
    fn reads_channels_metadata_and_rate() {
        let r = parse(&rows(2001, 100.0), "r.csv").unwrap();
        assert_eq!(r.len(), 2001);
        assert!((r.rate_hz - 100.0).abs() < 1e-9);
        assert_eq!(r.metadata, vec![("speed_mps".into(), "30".into())]);
        let names: Vec<_> = r.channels.iter().map(|(c, _)| c.name()).collect();
        assert_eq!(names, ["body_accel", "wheel_accel"]);
        assert_eq!(r.actuator_force[3], 0.0);
        assert!(!r.has_actuator);
        assert_eq!(r.body_channel(), Channel::BodyAccel);
    }

    #[test]
    fn a_rig_with_position_encoders_only_is_accepted() {
        let mut s = String::from("time,road_height,body_pos,wheel_pos,actuator_force\n");
        for k in 0..2001 {
            s.push_str(&format!(
                "{},0.001,0.002,0.001,{}\n",
                k as f64 / 100.0,
                k % 3
            ));
        }
        let r = parse(&s, "rig.csv").unwrap();
        assert_eq!(r.names(), ["body_pos", "wheel_pos"]);
        assert_eq!(r.body_channel(), Channel::BodyPos);
        assert!(r.has_actuator);
        assert_eq!(
            r.acceleration(Channel::BodyAccel),
            Some(AccelSource::Derived(0))
        );
        assert_eq!(
            r.acceleration(Channel::WheelAccel),
            Some(AccelSource::Derived(1))
        );
    }

    #[test]
    fn errors_name_file_line_and_column() {
        let e = error("time,road_height\n0,0\n");
        assert!(e.starts_with("r.csv:1: missing column 'body_accel'"), "{e}");
        assert!(e.contains("body_pos"), "{e}");
        let mut t = rows(2001, 100.0);
        t = t.replacen("0.05,0.001,0.1", "0.05,NaN,0.1", 1);
        let e = error(&t);
        assert!(
            e.starts_with("r.csv:8: column 'road_height'") && e.contains("not finite"),
            "{e}"
        );
        let t = rows(2001, 100.0).replacen("0.05,0.001,0.1,0.2", "0.05,0.001,abc,0.2", 1);
        let e = error(&t);
        assert!(e.starts_with("r.csv:8: column 'body_accel'"), "{e}");
        let t = rows(2001, 100.0).replacen("\n0.05,", "\n0.03,", 1);
        let e = error(&t);
        assert!(
            e.starts_with("r.csv:8: column 'time'") && e.contains("increase"),
            "{e}"
        );
        let t = rows(2001, 100.0).replacen("\n0.05,", "\n0.0501,", 1);
        let e = error(&t);
        assert!(
            e.starts_with("r.csv:8: column 'time'") && e.contains("jitter"),
            "{e}"
        );
        let e = error(&rows(1000, 100.0));
        assert!(
            e.starts_with("r.csv:1002: column 'time'") && e.contains("short"),
            "{e}"
        );
        let e = error(&rows(600, 20.0));
        assert!(e.contains("column 'time'") && e.contains("below"), "{e}");
        assert_eq!(e.lines().count(), 1);
    }
}
