//! `documentation/index.html` of both FMUs: the model contract (`../shared/spec/model.md`) in the
//! words a user of the FMU needs, with every table (variables, parameter sets, wear law) generated
//! from the variable table and the model constants so that the page cannot drift from the binary.
//!
//! The page is self-contained (inline style, no scripts, no external assets) and well-formed XML,
//! so a test can parse it.

use std::fmt::Write;

use qcar::fmi::instance::MAX_SUBSTEPS_PER_STEP;
use qcar::model::integrator::{MAX_APPLIED_FORCE, MAX_DISPLACEMENT, MAX_VELOCITY};
use qcar::model::params::{GROUP2_FACTORS, GROUP2_KM, MAX_KM, PARAMETER_SETS};
use qcar::model::{wear_factors, Params};
use qcar::model_description::{
    escape, real, typed_value, DEFAULT_STEP_SIZE, DEFAULT_STOP_TIME, MODEL_DESCRIPTION,
};
use qcar::variables::{
    parameters, Causality, Variability, Variable, INSTANTIATION_TOKEN, MIN_SOLVER_STEP,
    MODEL_IDENTIFIER, MODEL_VERSION, VARIABLES,
};

const STYLE: &str = "body{font-family:sans-serif;max-width:60em;margin:2em auto;padding:0 1em;line-height:1.45}\
table{border-collapse:collapse;margin:1em 0}th,td{border:1px solid #bbb;padding:.2em .5em;text-align:left;vertical-align:top}\
th{background:#eee}td.num{text-align:right;font-family:monospace}pre{background:#f6f6f6;padding:.6em;overflow-x:auto}\
code{background:#f6f6f6}.diff{font-weight:bold}";

/// Mileages of the km -> k table (every 50 000 km over the wear law's range).
const WEAR_TABLE_STEP_KM: f64 = 50_000.0;

/// The ten-line fmpy example. Kept here, next to the variable names it uses, and exercised by the
/// project's Python tests through the README.
pub const FMPY_EXAMPLE: &str = r##"import numpy as np
from fmpy import simulate_fmu

t = np.arange(0.0, 10.24, 0.001)
road = np.zeros(len(t), dtype=[('time', np.float64), ('road_height', np.float64)])
road['time'] = t
road['road_height'] = np.where(t >= 1.0, 0.01, 0.0)      # 10 mm step at t = 1 s
result = simulate_fmu('QuarterCar-fmi3.fmu', input=road, output_interval=0.001,
                      start_values={'degradation.k2': 0.83}, output=['body_pos', 'body_accel'])
print('peak body displacement [m]:', result['body_pos'].max())"##;

fn variability(v: Variability) -> &'static str {
    match v {
        Variability::Fixed => "fixed",
        Variability::Tunable => "tunable",
        Variability::Continuous => "continuous",
    }
}

fn unit(v: &Variable) -> String {
    escape(v.unit.unwrap_or("1"))
}

/// A value for a reader: tiny and huge bounds (the `1e-9` that stands for "> 0", `1e6`) in
/// exponent form.
fn readable(v: &Variable, value: f64) -> String {
    if value != 0.0 && !(1e-3..1e6).contains(&value.abs()) {
        format!("{value:e}")
    } else {
        typed_value(v.ty, value)
    }
}

/// The declared `min` and `max` of a variable for a table cell (empty where none is declared).
fn bounds(v: &Variable) -> (String, String) {
    let cell = |b: Option<f64>| b.map(|b| readable(v, b)).unwrap_or_default();
    (cell(v.min), cell(v.max))
}

/// The inputs and outputs with their value references and display units.
fn interface_table(out: &mut String) {
    out.push_str(
        "<table>\n<tr><th>name</th><th>causality</th><th>VR</th><th>unit</th><th>display unit</th>\
         <th>start</th><th>min</th><th>max</th><th>description</th></tr>\n",
    );
    let interface = VARIABLES
        .iter()
        .filter(|v| matches!(v.causality, Causality::Input | Causality::Output));
    for v in interface {
        let causality = if v.causality == Causality::Input {
            "input"
        } else {
            "output"
        };
        let start = qcar::variables::start_value(v)
            .map(|s| typed_value(v.ty, s))
            .unwrap_or_default();
        let (min, max) = bounds(v);
        let _ = writeln!(
            out,
            "<tr><td><code>{}</code></td><td>{causality}</td><td class=\"num\">{}</td><td>{}</td><td>{}</td>\
             <td class=\"num\">{start}</td><td class=\"num\">{min}</td><td class=\"num\">{max}</td><td>{}</td></tr>",
            escape(v.name),
            v.vr,
            unit(v),
            escape(v.display_unit.unwrap_or("")),
            escape(v.description)
        );
    }
    out.push_str("</table>\n");
}

/// Every parameter with its value in each named set; values that differ from `plausible` are bold.
fn parameter_table(out: &mut String) {
    let sets: Vec<(&str, Params)> = PARAMETER_SETS
        .iter()
        .map(|name| (*name, Params::named(name).expect("a built-in set")))
        .collect();
    out.push_str("<table>\n<tr><th>name</th><th>VR</th><th>unit</th>");
    for (name, _) in &sets {
        let _ = write!(out, "<th><code>{}</code></th>", escape(name));
    }
    out.push_str("<th>variability</th><th>min</th><th>max</th><th>description</th></tr>\n");
    for (v, p) in parameters() {
        let _ = write!(
            out,
            "<tr><td><code>{}</code></td><td class=\"num\">{}</td><td>{}</td>",
            escape(v.name),
            v.vr,
            unit(v)
        );
        let default = p.get(&sets[0].1);
        for (_, params) in &sets {
            let value = p.get(params);
            let class = if value == default { "num" } else { "num diff" };
            let _ = write!(
                out,
                "<td class=\"{class}\">{}</td>",
                typed_value(v.ty, value)
            );
        }
        let (min, max) = bounds(v);
        let _ = writeln!(
            out,
            "<td>{}</td><td class=\"num\">{min}</td><td class=\"num\">{max}</td><td>{}</td></tr>",
            variability(v.variability),
            escape(v.description)
        );
    }
    out.push_str("</table>\n");
}

/// The km -> (k1, k2, k3) table of the linear wear law.
fn wear_table(out: &mut String) {
    out.push_str(
        "<table>\n<tr><th>mileage [km]</th><th><code>degradation.k1</code> (spring)</th>\
         <th><code>degradation.k2</code> (damper)</th><th><code>degradation.k3</code> (tire)</th></tr>\n",
    );
    let rows = (MAX_KM / WEAR_TABLE_STEP_KM).round() as usize;
    for i in 0..=rows {
        let km = i as f64 * WEAR_TABLE_STEP_KM;
        let k = wear_factors(km).expect("the table stays inside the wear law's range");
        let _ = writeln!(
            out,
            "<tr><td class=\"num\">{km:.0}</td><td class=\"num\">{:.4}</td><td class=\"num\">{:.4}</td>\
             <td class=\"num\">{:.4}</td></tr>",
            k[0], k[1], k[2]
        );
    }
    out.push_str("</table>\n");
}

/// The whole page.
pub fn index_html() -> String {
    let plausible = Params::plausible();
    let [g1, g2, g3] = GROUP2_FACTORS;
    let mut out = String::new();
    let _ = write!(
        out,
        r##"<!DOCTYPE html>
<html lang="en">
<head>
<meta charset="utf-8"/>
<title>{id}: quarter-car vibration model</title>
<style>{STYLE}</style>
</head>
<body>
<h1>{id}: quarter-car vibration model with service-life degradation</h1>
<p>{description}.</p>
<p>Model version {version}, instantiation token (FMI 2.0 <code>guid</code>) <code>{token}</code>.
The FMU implements FMI 2.0 and FMI 3.0, each for Co-Simulation and Model Exchange, with
get/set and serialization of the FMU state and directional derivatives.</p>

<h2>Contents</h2>
<ul>
<li><a href="#frame">Frame, states and sign conventions</a></li>
<li><a href="#equations">Equations</a></li>
<li><a href="#effects">Optional physics</a></li>
<li><a href="#interface">Inputs and outputs</a></li>
<li><a href="#parameters">Parameters and parameter sets</a></li>
<li><a href="#wear">Wear law: mileage to degradation factors</a></li>
<li><a href="#solver">Solver and stability limits</a></li>
<li><a href="#platform">Supported platform and FMU contents</a></li>
<li><a href="#fmpy">Using the FMU from fmpy</a></li>
</ul>

<h2 id="frame">Frame, states and sign conventions</h2>
<ul>
<li>Vertical axis, <b>up positive</b>. <code>z1</code> is the wheel (unsprung mass <code>m1</code>),
<code>z2</code> the body (sprung mass <code>m2</code> plus <code>payload.mass</code>), <code>q</code> the
road height under the tire. All three are measured from the static equilibrium found at initialization
(<code>q = 0</code> there).</li>
<li>Continuous states, in the order Model Exchange exchanges them: <code>wheel_pos</code> z1,
<code>wheel_vel</code> v1, <code>body_pos</code> z2, <code>body_vel</code> v2, and
<code>actuator_applied_force</code> Fa (the state of the actuator's first-order lag; unused, with derivative 0,
while <code>actuator.lag</code> = 0) and <code>top_mount_deflection</code> u (the compression of the damper's
top mount; unused while <code>top_mount.stiffness</code> = 0, a rigid mount).
The initial state is the static equilibrium for the road height at initialization:
<code>z1 = z2 = road_height(t0)</code>, velocities 0, <code>Fa = actuator.gain * actuator_force(t0)</code>, so a
road that does not start at 0 causes no jolt.</li>
<li>Element deformations and forces are <b>compression positive</b>: a positive spring, damper or
suspension force pushes body and wheel apart; a positive tire force pushes the wheel up.</li>
<li><code>susp_travel = z2 - z1</code> is <b>positive in rebound</b> (body and wheel moving apart), the
opposite sign of the suspension compression.</li>
<li><code>actuator_force</code> is the actuator's command; the applied force <code>Fa</code> acts between body
and wheel, positive pushing them apart.</li>
<li><code>body_accel</code> and <code>wheel_accel</code> are z2'' and z1'' with gravity removed (zero at rest).
<code>tire_compression</code> is the total compression D (static part included), positive in contact.</li>
</ul>

<h2 id="equations">Equations</h2>
<p>Deformations (compression positive), with the static compressions <code>s0</code> and <code>D0</code>:</p>
<pre>s = s0 + (z1 - z2)      sdot = v1 - v2      d = z1 - z2      (suspension)
D = D0 + (q - z1)       Ddot = qdot - v1                     (tire; qdot = road_velocity)</pre>
<p>Forces [N] of the seed paper (eqs. 4 to 6), with the degradation factors k1, k2, k3 (eq. 9):</p>
<pre>Fs = k1 * (c1*s + c2*s^3)                                              (eq. 4, spring)
Fd = k2 * (x1 + x(sdot)*sdot + x4*sdot*|sdot|) * (x5 + x6*T(d / (3*sigma_dz)))   (eq. 5, damper)
     x(v) = x2 in compression (v &gt;= 0), x3 in rebound (v &lt; 0)
     T(u) = tanh(u)        (damper.tanh_mode = 0, default)
     T(u) = u - u^3/3      (damper.tanh_mode = 1, the paper's Maclaurin cubic, valid only for |u| &lt; 1)
Ft = k3 * (c3*D + c4*D^2 + c5*D^3)                                     (eq. 6, tire, for every D)</pre>
<p><code>k1</code> scales the spring, <code>k2</code> the whole damper force, <code>k3</code> the tire polynomial.
The forces of the optional effects below are not scaled by them.</p>
<p>Equations of motion (eqs. 7 and 8 in this frame), with <code>M2 = m2 + payload.mass</code> and
<code>g = gravity</code>:</p>
<pre>Fsusp = Fs + Fd + Ff + Fb + Fa + Fc             (Fc: the correction.* suspension terms, 0 by default)
lag * Fa' = gain * actuator_force - Fa        (lag = actuator.lag &gt; 0; Fa = gain * actuator_force if lag = 0)
Ftire = Ft + Fct + ct*Ddot, clamped to &gt;= 0 only if tire.lift_off   (Fct: the correction.* tire terms)
M2 * z2'' = Fsusp - M2*g
m1 * z1'' = Ftire - Fsusp - m1*g</pre>
<p>Static equilibrium (computed when leaving Initialization Mode, with v = 0, q = 0, Fa = 0 and the
degradation factors then in force): <code>s0</code> solves <code>Fs(s0) + k2*x1*x5 = M2*g</code>;
<code>D0</code> is the smallest positive root of <code>Ft(D0) = (m1 + M2)*g</code> at which <code>Ft</code> is
increasing. If there is no such root, or the parameters are not physical,
<code>ExitInitializationMode</code> returns an error with a log message. Every variable's declared
<code>min</code> and <code>max</code> (the tables below, and the modelDescription) are the range checks: a
setter refuses a NaN, an infinity or a value outside them at once, with an error naming the variable and the
bound, and applies nothing. The one rule between two parameters, <code>payload.mass &gt;= -0.5*m2</code>, is
checked when the model is initialized (or at once when a running model's <code>payload.mass</code> changes).
Changing a tunable parameter during a simulation does not recompute <code>s0</code> and <code>D0</code>:
the body sags or rises, as a real car whose springs age.</p>
<p>All forces are continuous in the state (the damper's compression/rebound switch, the lift-off clamp
and the bump stop are kinks, not jumps), so Model Exchange needs no event indicators. A state that
becomes non-finite, a displacement of more than {max_disp} m from the road under the tire, a speed of body or
wheel beyond {max_vel} m/s (no suspension motion, whatever the parameters) or an applied actuator force beyond
{max_fa:e} N (the largest <code>|actuator.gain * actuator_force|</code> the declared ranges allow) ends the
Co-Simulation step with an error status and a log message, and so does <code>CompletedIntegratorStep</code> in
Model Exchange, which also requires finite state derivatives; the instance then accepts only getters, the FMU
state functions, reset and free. No getter ever returns NaN or an infinity with an OK status: a value the
model cannot evaluate finitely at the current state, inputs and parameters (an output, a state derivative, a
directional or adjoint derivative) makes the call return an error naming the variable, and nothing is
written.</p>

<h2 id="effects">Optional physics (all off by default; the base model is the paper's)</h2>
<table>
<tr><th>effect</th><th>parameters</th><th>force</th></tr>
<tr><td>strut friction (dry, smoothed)</td><td><code>friction.force</code> Fc [N] = {ff}, <code>friction.v_eps</code> [m/s] = {fv}</td><td><code>Ff = Fc * tanh(sdot / v_eps)</code>, added to the suspension force</td></tr>
<tr><td>bump stop (compression)</td><td><code>bump_stop.gap</code> [m] = {bg} (free travel from the static equilibrium), <code>bump_stop.stiffness</code> kb [N/m] = {bk}</td><td><code>Fb = kb * max(0, d - gap)</code>, added to the suspension force</td></tr>
<tr><td>tire lift-off</td><td><code>tire.lift_off</code> [Boolean] = {lo}</td><td>total tire force clamped to &gt;= 0: the wheel can leave the road</td></tr>
<tr><td>tire damping</td><td><code>tire.damping</code> ct [N s/m] = {td}</td><td><code>ct * Ddot</code> added to the tire force (before the clamp)</td></tr>
<tr><td>payload (passengers, luggage)</td><td><code>payload.mass</code> [kg] = {pm}, from -0.5*m2 (a body lighter than m2) up</td><td>added to the sprung mass: <code>M2 = m2 + payload.mass</code></td></tr>
<tr><td>compliant damper top mount</td><td><code>top_mount.stiffness</code> km [N/m] = 0 (rigid), <code>top_mount.damping</code> cm [N s/m] = 0</td><td>the damper's force reaches the body through the mount: <code>km u + cm u' = Fd(sdot - u', d)</code> (a massless node; the damper force must rise with velocity; a stiff mount takes the short substeps its time constant c / km needs)</td></tr>
<tr><td>generic correction</td><td><code>correction.susp_d2</code>, <code>.susp_d3</code>, <code>.susp_v2</code>, <code>.susp_v3</code>, <code>.susp_dv</code>, <code>.susp_vc</code>, <code>.susp_kc</code>, <code>.susp_kr</code>, <code>.tire_d2</code>, <code>.tire_d3</code> = 0</td><td>added to the suspension force: <code>c_d2 d^2 + c_d3 d^3 + c_v2 sdot |sdot| + c_v3 sdot^3 + c_dv d sdot + c_vc max(sdot, 0) + c_kc tanh(max(sdot, 0) / 0.1 m/s) + c_kr tanh(min(sdot, 0) / 0.1 m/s)</code> (a compression-side slope and a valve knee on each side); to the tire force: <code>c_t2 (q - z1)^2 + c_t3 (q - z1)^3</code> (zero at rest: the equilibrium is unchanged). What the diagnosis fits when no named effect explains a mismatch</td></tr>
<tr><td>actuator (active suspension, rig shaker)</td><td><code>actuator.gain</code> [1] = 1, <code>actuator.lag</code> [s] = 0</td><td>the applied force follows <code>gain * actuator_force</code> through a first-order lag; when the lag is switched on mid-run its state starts at the force applied so far</td></tr>
</table>

<h2 id="interface">Inputs and outputs</h2>
<p>Outputs are in SI units; the display units (mm for displacements, g = 9.80665 m/s2 for accelerations)
are what an importer shows by default. In Model Exchange the derivatives <code>der(wheel_pos)</code>
(VR 30), <code>der(wheel_vel)</code> (31), <code>der(body_pos)</code> (32), <code>der(body_vel)</code> (33) and
<code>der(actuator_applied_force)</code> (34) and <code>der(top_mount_deflection)</code> (35) are also exposed, with
the local states <code>actuator_applied_force</code> (VR 13) and <code>top_mount_deflection</code> (VR 14).
<code>time</code> has VR 0.</p>
"##,
        id = MODEL_IDENTIFIER,
        description = escape(MODEL_DESCRIPTION),
        version = escape(MODEL_VERSION),
        token = escape(INSTANTIATION_TOKEN),
        ff = real(plausible.friction_force),
        fv = real(plausible.friction_v_eps),
        bg = real(plausible.bump_stop_gap),
        bk = real(plausible.bump_stop_stiffness),
        lo = plausible.tire_lift_off,
        td = real(plausible.tire_damping),
        pm = real(plausible.payload_mass),
        max_disp = real(MAX_DISPLACEMENT),
        max_vel = real(MAX_VELOCITY),
        max_fa = MAX_APPLIED_FORCE,
    );
    interface_table(&mut out);

    out.push_str(
        r##"
<h2 id="parameters">Parameters and parameter sets</h2>
<p>The start values are the <code>plausible</code> set. Fixed parameters can be set only until the
end of Initialization Mode; tunable ones may also change between communication steps (Co-Simulation) or at event
instants (Model Exchange) and take effect from the next step. Values of <code>paper-table1</code> that
differ from <code>plausible</code> are bold. A dimensionless parameter has unit 1.
<code>damper.tanh_mode</code> is an Integer (FMI 3.0: Int32), <code>tire.lift_off</code> a Boolean, all
others are Real (FMI 3.0: Float64).</p>
"##,
    );
    parameter_table(&mut out);
    out.push_str(
        r##"<ul>
<li><code>plausible</code> (default) keeps every printed value of the seed paper's Table 1 that is physical
and replaces the garbled ones with their most plausible reading. Linearized about the static
equilibrium with the mean damper slope (x2 + x3)/2, its modes are 2.04 Hz (damping ratio 0.21, the body)
and 14.3 Hz (0.44, the wheel hop); undamped 1.99 and 14.68 Hz.</li>
<li><code>paper-table1</code> is the table exactly as printed. Its damper gives an almost constant force
of about -42 N (x1*x5) with a negative slope: it injects energy, so the model is nearly undamped. Its
tire is usable only as the deflection from the unloaded tire (static deflection 66.9 mm, effective
stiffness 78.6 kN/m); about the equilibrium it has negative stiffness beyond 5 mm of extension and a
spurious equilibrium near D = -0.99 m. It selects the cubic <code>T(u) = u - u^3/3</code>, which is
non-monotone beyond |u| = 1 and changes sign at |u| = sqrt(3) = 1.73 (at u = 1.8 it gives -0.14 instead
of tanh's 0.95): the FMU logs one warning per instance the first time |u| exceeds 1. Use this set to
see what the paper's numbers do, not as a vehicle.</li>
</ul>
<p>Both sets are in the FMU's <code>resources/</code> folder as SSP 1.0 parameter-value files
(<code>plausible.ssv</code>, <code>paper-table1.ssv</code>: <code>ssv:ParameterSet</code> with typed values
and units) and as flat JSON objects of FMI names to values (<code>plausible.json</code>,
<code>paper-table1.json</code>; Booleans as 0/1), which the qcar tools read with <code>--params</code> and
fmpy takes as <code>start_values</code>.</p>
"##,
    );

    let _ = write!(
        out,
        r##"
<h2 id="wear">Wear law: mileage to degradation factors</h2>
<p>The FMU exposes the degradation factors themselves. Table 2 of the seed paper gives group 1 (new)
= (1, 1, 1) and group 2 (after {g2km} km) = ({g1}, {g2}, {g3}) for spring, damper and tire. Between and
beyond, the linear law of the paper's Fig. 3 holds:</p>
<pre>k_i(tau) = 1 - (1 - k_i,group2) * tau / {g2km} km        for 0 &lt;= tau &lt;= {max_km} km</pre>
<p>Tools that speak in kilometres convert with this law over 0 to {max_km} km (k3 = 0.4 there) and refuse
mileages outside that range. On <code>plausible</code>, group 2 lowers the body mode by about 0.12 Hz, its
damping ratio from 0.21 to 0.16 (body peak of the road-to-body transfer function about +9 %), and the
wheel mode from 14.3 to 12.8 Hz (its peak about -24 %); the rms suspension stroke grows by about 9 %.</p>
"##,
        g2km = real(GROUP2_KM),
        max_km = real(MAX_KM),
    );
    wear_table(&mut out);

    let _ = write!(
        out,
        r##"
<h2 id="solver">Solver and stability limits</h2>
<ul>
<li><b>Co-Simulation</b> integrates with fixed-step classical RK4. Each communication step h is cut into
<code>n = max(1, ceil(h / step - 1e-6))</code> equal substeps, landing exactly on t + h (the
tolerance keeps h = 0.0010000000000000002 one substep), with <code>step = min(solver.step, 2.5 / rate)</code>:
<code>solver.step</code> [s] is a fixed parameter, default {step} s, and <code>rate</code> [1/s] bounds the fastest
eigenvalue of the model linearized at rest (the damping slopes of the damper, the strut friction
<code>friction.force / friction.v_eps</code> and the tire damping over the wheel and body masses, plus the root of
the spring, bump-stop and tire stiffnesses over them; a top mount's <code>top_mount.stiffness</code> over the
damping in series with it; <code>1 / actuator.lag</code>). RK4's stability region reaches 2.78 on the real
axis and 2.83 on the imaginary one: a stiff effect (much friction on a light wheel, a stiff stop or mount)
is simulated with as many substeps as it needs instead of diverging. Where nothing is stiff (every named
set, the effects at their usual sizes) <code>step</code> is <code>solver.step</code>. A parameter set that would
need substeps below {min_step:e} s is refused with an error naming the element. Inputs are held over each
communication step (zero-order hold; the FMU does not interpolate inputs), so a finer communication step
follows a road more closely, while for the same held input the result does not depend on the substep count
beyond the integrator's own error. Outputs read after a step belong to the state at t + h and the input
still held from that step.</li>
<li><b>Cost of a step.</b> One RK4 substep costs about 0.15 to 0.25 &#181;s on the project's x86_64 machine.
<code>solver.step</code> has the declared minimum {min_step:e} s, so that a 1 s communication step is at most
10^6 substeps, measured at 0.22 to 0.25 s of CPU (a step of 1e-9 s made <code>doStep(h = 1)</code> run for
minutes). One <code>doStep</code> takes at most {max_substeps:e} substeps: a longer communication step (more than
1000 s at the default {step} s, less where the stiffness shortens the substep) is refused with an error naming
h, the substep (and the stiffness that asked for it) and the limit, and the instance stays usable, so no
legal step size hangs the importer.</li>
<li><b>Model Exchange</b> leaves the integration to the importer's solver and its handling of the
inputs. fmpy's CVode driver, for one, sets the inputs only at output points and lets CVode step up to
(stop - start)/50 ahead of them: on a road that stays flat for a while the response comes late (a 10 mm
step at 1 s of the default experiment shows about 60 ms late), while on a road that moves from the start
Model Exchange and Co-Simulation agree to a fraction of a percent. For road inputs prefer
Co-Simulation.</li>
<li><b>Stiffness from friction.</b> Near sdot = 0 the smoothed friction acts as a damper of slope
Fc/v_eps between body and wheel, an eigenvalue of about -(Fc/v_eps)*(1/m1 + 1/M2). With
<code>friction.v_eps</code> = 5 mm/s on the <code>plausible</code> masses the 1 ms <code>solver.step</code> serves up
to about <code>friction.force</code> = 300 N; beyond, Co-Simulation takes shorter substeps by the rule above (1 kN
takes about 0.3 ms). In Model Exchange the importer's solver must cope: use a stiff one (CVode BDF).</li>
<li>The wheel-hop mode near 14 Hz (|lambda|*solver.step of about 0.09 at 1 ms) and the body mode near
2 Hz are far from the RK4 limit; the default step resolves them with about 70 and 500 steps per period.</li>
<li><code>paper-table1</code> is nearly undamped: its free oscillations barely decay, and with the cubic
T(u) any suspension travel beyond 3*sigma_dz = {cubic_mm:.0} mm leaves the range where the damper law is valid.</li>
</ul>

<h2 id="platform">Supported platform and FMU contents</h2>
<p>Binaries for <b>x86_64 Linux only</b> (a 64-bit glibc Linux): <code>binaries/linux64/{id}.so</code> in
the FMI 2.0 FMU, <code>binaries/x86_64-linux/{id}.so</code> in the FMI 3.0 FMU. No sources, no other
platforms. The default experiment runs from 0 to {stop} s with a step of {step_size} s. Besides the
binary and <code>modelDescription.xml</code>, the FMU holds this page and the parameter sets in
<code>resources/</code>.</p>

<h2 id="fmpy">Using the FMU from fmpy</h2>
<p>A 10 mm road step with a worn damper (group 2, k2 = 0.83), in Co-Simulation (the default when the
FMU supports it; add <code>fmi_type='ModelExchange'</code> for Model Exchange):</p>
<pre>{example}</pre>
</body>
</html>
"##,
        step = real(plausible.solver_step),
        min_step = MIN_SOLVER_STEP,
        max_substeps = MAX_SUBSTEPS_PER_STEP as f64,
        cubic_mm = 3.0 * Params::paper_table1().sigma_dz * 1000.0,
        id = MODEL_IDENTIFIER,
        stop = real(DEFAULT_STOP_TIME),
        step_size = real(DEFAULT_STEP_SIZE),
        example = escape(FMPY_EXAMPLE),
    );
    out
}
