//! Recordings (`../shared/spec/diagnosis.md`, "Recording file"): `# key: value` comment lines, one
//! header row, then numbers. Required columns `time`, `road_height`, `body_accel`; optional
//! measured channels `wheel_accel`, `susp_travel`, `body_pos`, `wheel_pos` and the input
//! `actuator_force`. Every error is one line naming the file, the line and the column.

use std::path::Path;

use super::DiagnosisError;
use crate::timeseries::{self, Sampling};

/// Lowest accepted sampling rate [Hz].
pub const MIN_RATE_HZ: f64 = 50.0;
/// Shortest accepted recording [s].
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
}

/// A validated recording: uniform time axis, the road, the actuator force and the measured
/// channels (body_accel always first).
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
    /// Measured output channels present in the file, in [`Channel::ALL`] order.
    pub channels: Vec<(Channel, Vec<f64>)>,
    /// Sampling rate [Hz] from the nominal interval.
    pub rate_hz: f64,
}

impl Recording {
    pub fn len(&self) -> usize {
        self.time.len()
    }

    pub fn is_empty(&self) -> bool {
        self.time.is_empty()
    }

    /// Nominal sampling interval [s].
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
}

/// Reads and validates a recording file.
pub fn read(path: &Path) -> Result<Recording, DiagnosisError> {
    let name = path.display().to_string();
    let text = std::fs::read_to_string(path)
        .map_err(|e| DiagnosisError::Input(format!("{name}: cannot read: {e}")))?;
    parse(&text, &name)
}

/// [`read`] on text in memory; `origin` names the file in errors. The columns come through the
/// project's one reader ([`timeseries::parse_table`]: finite numbers, uniform time); the rate and
/// the length are the contract's own limits.
pub fn parse(text: &str, origin: &str) -> Result<Recording, DiagnosisError> {
    let optional: Vec<&str> = std::iter::once("actuator_force")
        .chain(Channel::ALL[1..].iter().map(|c| c.name()))
        .collect();
    let table = timeseries::parse_table(
        text,
        origin,
        &["road_height", "body_accel"],
        &optional,
        Sampling::Uniform,
    )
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
    let mut required = table.required.into_iter();
    let (road_height, body) = (required.next().unwrap(), required.next().unwrap());
    let mut optional = table.optional.into_iter();
    let actuator_force = optional.next().flatten().unwrap_or_else(|| vec![0.0; n]);
    let mut channels = vec![(Channel::BodyAccel, body)];
    channels.extend(
        Channel::ALL[1..]
            .iter()
            .zip(optional)
            .filter_map(|(&c, values)| values.map(|v| (c, v))),
    );
    Ok(Recording {
        file: origin.to_string(),
        metadata: table.comments,
        time: table.time,
        road_height,
        actuator_force,
        channels,
        rate_hz: table.rate_hz,
    })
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
    }

    #[test]
    fn errors_name_file_line_and_column() {
        let e = error("time,road_height\n0,0\n");
        assert!(e.starts_with("r.csv:1: missing column 'body_accel'"), "{e}");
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
