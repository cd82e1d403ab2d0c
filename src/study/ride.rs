//! Ride comfort (ISO 2631-1, [`crate::comfort`]) and the related rms figures: per set, group
//! and record, and against mileage along the wear law.
//!
//! The VDV grows with exposure time (fourth root of the duration), so it compares runs of the
//! same record only. The dynamic tire load is the standard deviation of the tire force about its
//! mean; the suspension travel rms is about the static equilibrium.

use super::analysis::{Results, RunAnalysis};
use super::manifest::{ParamSet, Record};
use super::tables::{col, Cell, Format, Table};
use crate::comfort::comfort_wording;

fn change_pct(new: f64, old: f64) -> f64 {
    100.0 * (new / old - 1.0)
}

/// The comfort table (`tables/comfort`): every set, record and group, group 2 also as a
/// change from group 1.
pub fn comfort_table(results: &Results) -> Table {
    let mut t = Table::new(
        "comfort",
        "Ride comfort (ISO 2631-1, Wk) and rms responses per set, record and group",
        vec![
            col("set", "set", "", Format::Int),
            col("record", "record", "", Format::Int),
            col("group", "group", "", Format::Int),
            col("duration_s", "duration", "s", Format::Fixed(2)),
            col("aw", "a_w", "m/s²", Format::Fixed(4)),
            col("aw_change_pct", "Δa_w", "%", Format::Signed(1)),
            col("vdv", "VDV", "m/s^1.75", Format::Fixed(4)),
            col("vdv_change_pct", "ΔVDV", "%", Format::Signed(1)),
            col("crest_factor", "crest factor", "", Format::Fixed(2)),
            col("wording", "ISO 2631-1 wording", "", Format::Int),
            col("rms_body_accel", "rms body accel", "m/s²", Format::Fixed(4)),
            col(
                "rms_susp_travel_mm",
                "rms susp travel",
                "mm",
                Format::Fixed(3),
            ),
            col("susp_travel_change_pct", "Δ travel", "%", Format::Signed(1)),
            col(
                "rms_tire_load_n",
                "rms dyn tire load",
                "N",
                Format::Fixed(1),
            ),
            col(
                "tire_load_change_pct",
                "Δ tire load",
                "%",
                Format::Signed(1),
            ),
        ],
    );
    for set in ParamSet::ALL {
        for record in Record::ALL {
            let g1 = results.ok(set, 1, record);
            for group in [1, 2] {
                let run = results.run(set, group, record);
                let a = run.outcome.as_ref().ok();
                let why = "run failed";
                let change = |f: fn(&RunAnalysis) -> f64| -> Cell {
                    if group == 1 {
                        return Cell::Missing("reference".into());
                    }
                    match (a, g1) {
                        (Some(a), Some(b)) => Cell::Num(change_pct(f(a), f(b))),
                        _ => Cell::Missing(why.into()),
                    }
                };
                let value = |f: fn(&RunAnalysis) -> f64| Cell::maybe(a.map(f), why);
                t.push(vec![
                    Cell::text(set.name()),
                    Cell::text(record.name()),
                    Cell::Num(group as f64),
                    value(|a| (a.samples - 1) as f64 / a.rate_hz),
                    value(|a| a.comfort.weighted_rms),
                    change(|a| a.comfort.weighted_rms),
                    value(|a| a.comfort.vdv),
                    change(|a| a.comfort.vdv),
                    value(|a| a.comfort.crest_factor),
                    match a {
                        Some(a) => Cell::text(comfort_wording(a.comfort.weighted_rms)),
                        None => Cell::Missing(why.into()),
                    },
                    value(|a| a.rms_body_accel),
                    value(|a| 1e3 * a.rms_susp_travel),
                    change(|a| a.rms_susp_travel),
                    value(|a| a.rms_tire_load),
                    change(|a| a.rms_tire_load),
                ]);
            }
        }
    }
    t
}

/// The mileage table (`tables/mileage`): comfort, rms responses and the linearization's modes
/// per mileage.
pub fn mileage_table(results: &Results) -> Table {
    let mut t = Table::new(
        "mileage",
        "Comfort and modes against mileage (wear law k_i = 1 - (1 - k_i,group2) km / 200 000)",
        vec![
            col("km", "mileage", "km", Format::Int),
            col("k1", "k1 spring", "", Format::Fixed(4)),
            col("k2", "k2 damper", "", Format::Fixed(4)),
            col("k3", "k3 tire", "", Format::Fixed(4)),
            col("aw", "a_w", "m/s²", Format::Fixed(4)),
            col("aw_change_pct", "Δa_w from 0 km", "%", Format::Signed(1)),
            col("vdv", "VDV", "m/s^1.75", Format::Fixed(4)),
            col("crest_factor", "crest factor", "", Format::Fixed(2)),
            col("wording", "ISO 2631-1 wording", "", Format::Int),
            col(
                "rms_susp_travel_mm",
                "rms susp travel",
                "mm",
                Format::Fixed(3),
            ),
            col(
                "rms_tire_load_n",
                "rms dyn tire load",
                "N",
                Format::Fixed(1),
            ),
            col("body_mode_hz", "body mode f", "Hz", Format::Fixed(3)),
            col("body_damping_ratio", "body mode ζ", "", Format::Fixed(3)),
            col("wheel_mode_hz", "wheel mode f", "Hz", Format::Fixed(2)),
        ],
    );
    let first = results
        .mileage
        .first()
        .and_then(|m| m.outcome.as_ref().ok())
        .map(|a| a.comfort.weighted_rms);
    for m in &results.mileage {
        let a = m.outcome.as_ref().ok();
        let why = "run failed";
        let mode = |name: &str| {
            m.linear
                .as_ref()
                .ok()
                .and_then(|l| l.mode(name))
                .map(|m| (m.frequency_hz, m.damping_ratio))
        };
        t.push(vec![
            Cell::Num(m.entry.km),
            Cell::Num(m.entry.k[0]),
            Cell::Num(m.entry.k[1]),
            Cell::Num(m.entry.k[2]),
            Cell::maybe(a.map(|a| a.comfort.weighted_rms), why),
            Cell::maybe(
                a.zip(first)
                    .map(|(a, f)| change_pct(a.comfort.weighted_rms, f)),
                why,
            ),
            Cell::maybe(a.map(|a| a.comfort.vdv), why),
            Cell::maybe(a.map(|a| a.comfort.crest_factor), why),
            match a {
                Some(a) => Cell::text(comfort_wording(a.comfort.weighted_rms)),
                None => Cell::Missing(why.into()),
            },
            Cell::maybe(a.map(|a| 1e3 * a.rms_susp_travel), why),
            Cell::maybe(a.map(|a| a.rms_tire_load), why),
            Cell::maybe(mode("body").map(|m| m.0), "no mode"),
            Cell::maybe(mode("body").map(|m| m.1), "no mode"),
            Cell::maybe(mode("wheel hop").map(|m| m.0), "no mode"),
        ]);
    }
    t
}
