//! Model parameters: the values of `../shared/spec/model.md`, the two named sets, and the rules
//! that make a set physical.

use super::ModelError;

/// How the damper's position term evaluates `T(u)` in eq. 5.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum TanhMode {
    /// `tanh(u)` (default).
    Exact,
    /// The paper's Maclaurin cubic `u - u^3/3`: valid only for `|u| < 1`.
    Cubic,
}

impl TanhMode {
    pub fn from_code(code: i64) -> Option<Self> {
        match code {
            0 => Some(Self::Exact),
            1 => Some(Self::Cubic),
            _ => None,
        }
    }

    pub fn code(self) -> i32 {
        match self {
            Self::Exact => 0,
            Self::Cubic => 1,
        }
    }
}

/// Every parameter of the quarter car, in SI units. Field names follow the FMI names of model.md
/// (`spring.c1` is `c1`, `friction.force` is `friction_force`, ...).
#[derive(Debug, Clone, PartialEq)]
pub struct Params {
    pub m1: f64,
    pub m2: f64,
    pub c1: f64,
    pub c2: f64,
    pub c3: f64,
    pub c4: f64,
    pub c5: f64,
    pub x1: f64,
    pub x2: f64,
    pub x3: f64,
    pub x4: f64,
    pub x5: f64,
    pub x6: f64,
    pub sigma_dz: f64,
    pub tanh_mode: TanhMode,
    pub k1: f64,
    pub k2: f64,
    pub k3: f64,
    pub gravity: f64,
    pub solver_step: f64,
    pub friction_force: f64,
    pub friction_v_eps: f64,
    pub bump_stop_gap: f64,
    pub bump_stop_stiffness: f64,
    pub tire_lift_off: bool,
    pub tire_damping: f64,
    pub payload_mass: f64,
    pub actuator_gain: f64,
    pub actuator_lag: f64,
    /// Compliant damper top mount: series stiffness km [N/m] (0: rigid, the damper on the body)
    /// and damping cm [N s/m] between the damper and the body.
    pub top_mount_stiffness: f64,
    pub top_mount_damping: f64,
    /// A generic correction of the suspension force \[N\]: coefficients of d^2, d^3, sdot |sdot|,
    /// sdot^3, d sdot, max(sdot, 0) and the two knees tanh(max(sdot, 0) / v_k) and
    /// tanh(min(sdot, 0) / v_k) (d = z1 - z2, sdot its rate, v_k = [`KNEE_VELOCITY`]), and of the
    /// tire force: of Δ^2 and Δ^3 (Δ = q - z1, the dynamic tire compression). All 0 by default.
    pub correction: Correction,
}

/// The velocity [m/s] of the generic correction's knee terms: where a damper's valves typically
/// blow off (0.05 to 0.3 m/s), so a tanh with it bends the force curve as a digressive valve does.
pub const KNEE_VELOCITY: f64 = 0.1;

/// The generic correction's coefficients (see [`Params::correction`]).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Correction {
    pub susp_d2: f64,
    pub susp_d3: f64,
    pub susp_v2: f64,
    pub susp_v3: f64,
    pub susp_dv: f64,
    pub susp_vc: f64,
    pub susp_kc: f64,
    pub susp_kr: f64,
    pub tire_d2: f64,
    pub tire_d3: f64,
}

impl Correction {
    /// The coefficients with their FMI names, in variable-table order.
    pub fn named(&self) -> [(&'static str, f64); 10] {
        [
            ("correction.susp_d2", self.susp_d2),
            ("correction.susp_d3", self.susp_d3),
            ("correction.susp_v2", self.susp_v2),
            ("correction.susp_v3", self.susp_v3),
            ("correction.susp_dv", self.susp_dv),
            ("correction.susp_vc", self.susp_vc),
            ("correction.susp_kc", self.susp_kc),
            ("correction.susp_kr", self.susp_kr),
            ("correction.tire_d2", self.tire_d2),
            ("correction.tire_d3", self.tire_d3),
        ]
    }

    pub fn is_zero(&self) -> bool {
        self.named().iter().all(|(_, v)| *v == 0.0)
    }
}

/// The named parameter sets of model.md.
pub const PARAMETER_SETS: [&str; 2] = ["plausible", "paper-table1"];

impl Default for Params {
    fn default() -> Self {
        Self::plausible()
    }
}

impl Params {
    /// The `plausible` set (default): printed values where physical, the most plausible reading
    /// of the garbled ones (seed-findings.md): body mode about 2.0 Hz, wheel hop about 14 Hz.
    pub fn plausible() -> Self {
        Self {
            m1: 27.5,
            m2: 250.0,
            c1: 50_000.0,
            c2: 10_000.0,
            c3: 150_000.0,
            c4: 1.0e6,
            c5: 0.0,
            x1: 0.0,
            x2: 1200.0,
            x3: 3000.0,
            x4: -300.0,
            x5: 1.0,
            x6: 0.1,
            sigma_dz: 0.01,
            tanh_mode: TanhMode::Exact,
            k1: 1.0,
            k2: 1.0,
            k3: 1.0,
            gravity: 9.81,
            solver_step: 0.001,
            friction_force: 0.0,
            friction_v_eps: 0.005,
            bump_stop_gap: 0.05,
            bump_stop_stiffness: 0.0,
            tire_lift_off: false,
            tire_damping: 0.0,
            payload_mass: 0.0,
            actuator_gain: 1.0,
            actuator_lag: 0.0,
            top_mount_stiffness: 0.0,
            top_mount_damping: 0.0,
            correction: Correction::default(),
        }
    }

    /// The `paper-table1` set: Table 1 exactly as printed (nearly undamped, see seed-findings.md).
    pub fn paper_table1() -> Self {
        Self {
            c3: 5000.0,
            c4: 500_000.0,
            c5: 500_000.0,
            x1: 20.25,
            x2: 0.008,
            x3: 0.02,
            x4: -9.51,
            x5: -2.091,
            x6: 0.0015,
            tanh_mode: TanhMode::Cubic,
            ..Self::plausible()
        }
    }

    /// A built-in set by its model.md name.
    pub fn named(name: &str) -> Option<Self> {
        match name {
            "plausible" => Some(Self::plausible()),
            "paper-table1" => Some(Self::paper_table1()),
            _ => None,
        }
    }

    /// Sprung mass including payload, `M2 = m2 + payload.mass`.
    pub fn sprung_mass(&self) -> f64 {
        self.m2 + self.payload_mass
    }

    /// Checks that the set describes a physical quarter car. Returns the first violated rule.
    ///
    /// Every parameter must lie in its declared range, the `min`/`max` of the variable table
    /// ([`Params::check_declared_ranges`], the same check as the FMI setters'). The rules that the
    /// table cannot express, because they relate two parameters, are checked here:
    /// - a top mount needs a damper whose force rises with velocity;
    /// - `payload.mass >= -0.5 * m2` (a body lighter than the nominal, down to half of it).
    pub fn validate(&self) -> Result<(), ModelError> {
        self.check_declared_ranges()?;
        if self.top_mount_stiffness > 0.0 {
            // The mount's massless node needs the damper force to rise with velocity (it is
            // inverted for the damper's own velocity). How stiff it may be is the integrator's
            // matter: RK4 takes the substeps its time constant c / km needs
            // ([`super::stiffness`]).
            let shape = self.x5 - self.x6.abs();
            let slope = self.x2.min(self.x3);
            if !(shape > 0.0 && slope > 0.0 && self.k2 > 0.0) {
                return Err(ModelError::NonPhysical(format!(
                    "top_mount.stiffness = {} needs a damper whose force rises with velocity (damper.x2, damper.x3 > 0, damper.x5 > |damper.x6|, degradation.k2 > 0)",
                    self.top_mount_stiffness
                )));
            }
        }
        // A body lighter than the nominal is a negative payload, down to half the nominal mass.
        if self.payload_mass < -0.5 * self.m2 {
            return Err(ModelError::NonPhysical(format!(
                "payload.mass = {} must be >= -0.5 * m2 = {}",
                self.payload_mass,
                -0.5 * self.m2
            )));
        }
        Ok(())
    }

    /// Checks every parameter against its declared range in the variable table
    /// ([`crate::variables::Variable::check_range`]): finite, `>= min`, `<= max`.
    pub fn check_declared_ranges(&self) -> Result<(), ModelError> {
        for (v, p) in crate::variables::parameters() {
            v.check_range(p.get(self))
                .map_err(ModelError::NonPhysical)?;
        }
        Ok(())
    }
}

/// Mileage at which the group 2 factors of Table 2 apply.
pub const GROUP2_KM: f64 = 200_000.0;
/// Table 2, group 2 (after 200 000 km): springs, dampers, tires.
pub const GROUP2_FACTORS: [f64; 3] = [0.95, 0.83, 0.70];
/// The linear wear law is defined up to this mileage (k3 = 0.4 there); beyond, tools refuse.
pub const MAX_KM: f64 = 400_000.0;

/// Degradation factors (k1, k2, k3) after `km` kilometres, by the linear law of Fig. 3:
/// `k_i(tau) = 1 - (1 - k_i,group2) * tau / 200000 km`.
pub fn wear_factors(km: f64) -> Result<[f64; 3], ModelError> {
    if !(0.0..=MAX_KM).contains(&km) {
        return Err(ModelError::NonPhysical(format!(
            "mileage {km} km is outside the wear law's range 0 to {MAX_KM} km"
        )));
    }
    Ok(GROUP2_FACTORS.map(|g| 1.0 - (1.0 - g) * km / GROUP2_KM))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn wear_law_hits_table2_and_its_range_ends() {
        assert_eq!(wear_factors(0.0).unwrap(), [1.0, 1.0, 1.0]);
        let g2 = wear_factors(200_000.0).unwrap();
        for (k, g) in g2.iter().zip(GROUP2_FACTORS) {
            assert!((k - g).abs() < 1e-15);
        }
        assert!((wear_factors(400_000.0).unwrap()[2] - 0.4).abs() < 1e-12);
        assert!(wear_factors(400_001.0).is_err());
        assert!(wear_factors(-1.0).is_err());
    }

    #[test]
    fn validation_names_the_broken_parameter() {
        let p = Params {
            m1: -1.0,
            ..Params::plausible()
        };
        let msg = p.validate().unwrap_err().to_string();
        assert!(msg.contains("m1"), "{msg}");
        let p = Params {
            tire_damping: f64::NAN,
            ..Params::plausible()
        };
        assert!(p
            .validate()
            .unwrap_err()
            .to_string()
            .contains("tire.damping"));
        Params::plausible().validate().unwrap();
        Params::paper_table1().validate().unwrap();
    }

    #[test]
    fn validation_uses_the_declared_minimum_not_zero() {
        // 5e-324 kg is > 0 but far below the declared 0.01 kg: it made wheel_accel -inf.
        let min = crate::variables::by_name("m1").unwrap().min.unwrap();
        for m1 in [5e-324, 0.5 * min, -0.0] {
            let msg = Params {
                m1,
                ..Params::plausible()
            }
            .validate()
            .unwrap_err()
            .to_string();
            assert!(
                msg.contains("m1") && msg.contains("minimum 0.01 kg"),
                "{msg}"
            );
        }
        Params {
            m1: min,
            m2: min,
            ..Params::plausible()
        }
        .validate()
        .unwrap();
        let step = crate::variables::by_name("solver.step")
            .unwrap()
            .min
            .unwrap();
        let msg = Params {
            solver_step: 0.999 * step,
            ..Params::plausible()
        }
        .validate()
        .unwrap_err()
        .to_string();
        assert!(
            msg.contains("solver.step") && msg.contains("minimum 1e-6 s"),
            "{msg}"
        );
        let msg = Params {
            actuator_gain: 1e300,
            ..Params::plausible()
        }
        .validate()
        .unwrap_err()
        .to_string();
        assert!(
            msg.contains("actuator.gain") && msg.contains("maximum"),
            "{msg}"
        );
        // The relative rule the table cannot express.
        let msg = Params {
            payload_mass: -126.0,
            ..Params::plausible()
        }
        .validate()
        .unwrap_err()
        .to_string();
        assert!(
            msg.contains("payload.mass") && msg.contains("-0.5 * m2"),
            "{msg}"
        );
    }
}
