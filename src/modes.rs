//! `qcar modes`: the linearization about the static equilibrium rendered as text and JSON.

use serde_json::{json, Value};

use crate::model::linear::{linearize, Linearization, INPUT_NAMES, STATE_NAMES};
use crate::model::{static_equilibrium, ModelError, Params};

/// The modes, the equilibrium and the A, B, C, D matrices as one JSON document.
pub fn modes_json(p: &Params) -> Result<Value, ModelError> {
    let lin = linearize(p)?;
    let eq = static_equilibrium(p)?;
    let modes: Vec<Value> = lin
        .modes()
        .iter()
        .map(|m| {
            json!({
                "name": m.name,
                "frequency_hz": m.frequency_hz,
                "damping_ratio": m.damping_ratio,
                "damped_frequency_hz": m.damped_frequency_hz,
                "shape": {
                    "wheel_pos": {"magnitude": m.shape[0].0, "phase_deg": m.shape[0].1},
                    "body_pos": {"magnitude": m.shape[1].0, "phase_deg": m.shape[1].1},
                },
            })
        })
        .collect();
    Ok(json!({
        "linearization": "static equilibrium, road 0, damper slope (x2 + x3)/2",
        "equilibrium": {"s0_m": eq.s0, "d0_m": eq.d0},
        "modes": modes,
        "states": STATE_NAMES,
        "inputs": INPUT_NAMES,
        "outputs": Linearization::output_names(),
        "A": lin.a,
        "B": lin.b,
        "C": lin.c,
        "D": lin.d,
    }))
}

/// A human-readable summary: modes, then the matrices.
pub fn modes_text(p: &Params) -> Result<String, ModelError> {
    let lin = linearize(p)?;
    let eq = static_equilibrium(p)?;
    let mut out = format!(
        "Linearization about the static equilibrium (s0 = {:.6} m, D0 = {:.6} m; damper slope (x2 + x3)/2)\n\n",
        eq.s0, eq.d0
    );
    out.push_str("mode        f_n [Hz]   zeta    f_d [Hz]   shape |wheel|, |body| (phase deg)\n");
    for m in lin.modes() {
        out.push_str(&format!(
            "{:<10} {:>9.4} {:>7.4} {:>10.4}   {:.4} ({:+.1}), {:.4} ({:+.1})\n",
            m.name,
            m.frequency_hz,
            m.damping_ratio,
            m.damped_frequency_hz,
            m.shape[0].0,
            m.shape[0].1,
            m.shape[1].0,
            m.shape[1].1
        ));
    }
    let matrix = |name: &str, rows: &[Vec<f64>], row_names: &[&str], col_names: &[&str]| {
        let mut s = format!(
            "\n{name}  (rows: {}; columns: {})\n",
            row_names.join(", "),
            col_names.join(", ")
        );
        for (row, label) in rows.iter().zip(row_names) {
            s.push_str(&format!("  {label:<17}"));
            for v in row {
                s.push_str(&format!(" {v:>13.6e}"));
            }
            s.push('\n');
        }
        s
    };
    let outputs = Linearization::output_names();
    out.push_str(&matrix(
        "A",
        &lin.a.map(|r| r.to_vec()),
        &STATE_NAMES.map(|n| n),
        &STATE_NAMES,
    ));
    out.push_str(&matrix(
        "B",
        &lin.b.map(|r| r.to_vec()),
        &STATE_NAMES,
        &INPUT_NAMES,
    ));
    out.push_str(&matrix(
        "C",
        &lin.c.map(|r| r.to_vec()),
        &outputs,
        &STATE_NAMES,
    ));
    out.push_str(&matrix(
        "D",
        &lin.d.map(|r| r.to_vec()),
        &outputs,
        &INPUT_NAMES,
    ));
    Ok(out)
}
