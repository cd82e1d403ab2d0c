//! The control law: skyhook on the body velocity, optional groundhook on the wheel velocity,
//! saturated.
//!
//! Sign convention (model.md): `actuator_force` pushes body and wheel apart when positive, so it
//! accelerates the body upward (`M2 z2'' = ... + Fa`) and the wheel downward
//! (`m1 z1'' = ... - Fa`). A force `-c_sky * v2` therefore acts on the body as a damper to an
//! inertial "sky" (it opposes the body's absolute velocity), and `+c_ground * v1` acts on the
//! wheel as `-c_ground * v1`, a damper to the ground.

/// The controller's parameters (all tunable FMI parameters).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Gains {
    /// `c_sky` [N s/m]: skyhook damping on the body's absolute velocity.
    pub c_sky: f64,
    /// `c_ground` [N s/m]: groundhook damping on the wheel's absolute velocity.
    pub c_ground: f64,
    /// `force.max` \[N\]: the actuator's force limit, `|actuator_force| <= force.max`.
    pub force_max: f64,
}

/// Start values of the FMU's parameters.
pub const DEFAULT_GAINS: Gains = Gains {
    c_sky: 2500.0,
    c_ground: 0.0,
    force_max: 2000.0,
};

impl Default for Gains {
    fn default() -> Self {
        DEFAULT_GAINS
    }
}

impl Gains {
    /// Every gain must be finite and non-negative: a negative damping constant would feed
    /// energy into the car, a negative limit is no limit.
    pub fn validate(&self) -> Result<(), String> {
        for (name, v) in [
            ("c_sky", self.c_sky),
            ("c_ground", self.c_ground),
            ("force.max", self.force_max),
        ] {
            check_gain(name, v)?;
        }
        Ok(())
    }
}

/// One parameter's check, for a setter that changes only that one.
pub fn check_gain(name: &str, value: f64) -> Result<(), String> {
    if value.is_finite() && value >= 0.0 {
        Ok(())
    } else {
        Err(format!("{name} = {value} must be finite and >= 0"))
    }
}

/// The force the controller commands for the measured body and wheel velocities [m/s].
pub fn actuator_force(gains: &Gains, body_vel: f64, wheel_vel: f64) -> f64 {
    let demand = -gains.c_sky * body_vel + gains.c_ground * wheel_vel;
    demand.clamp(-gains.force_max, gains.force_max)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn skyhook_opposes_the_body_velocity_and_groundhook_the_wheel_velocity() {
        let g = Gains {
            c_sky: 1000.0,
            c_ground: 500.0,
            force_max: 1e9,
        };
        // Body moving up: the force pulls body and wheel together (negative), braking the body.
        assert_eq!(actuator_force(&g, 0.1, 0.0), -100.0);
        // Wheel moving up: the force pushes them apart, i.e. pushes the wheel down.
        assert_eq!(actuator_force(&g, 0.0, 0.1), 50.0);
        assert_eq!(actuator_force(&g, 0.1, 0.1), -50.0);
    }

    #[test]
    fn the_force_is_saturated_symmetrically() {
        let g = Gains {
            c_sky: 1000.0,
            c_ground: 0.0,
            force_max: 80.0,
        };
        assert_eq!(actuator_force(&g, 0.1, 0.0), -80.0);
        assert_eq!(actuator_force(&g, -0.1, 0.0), 80.0);
        assert_eq!(actuator_force(&g, 0.05, 0.0), -50.0);
        let off = Gains {
            force_max: 0.0,
            ..g
        };
        assert_eq!(actuator_force(&off, 0.1, 0.0), 0.0);
    }

    #[test]
    fn negative_or_non_finite_gains_are_refused() {
        assert!(DEFAULT_GAINS.validate().is_ok());
        for bad in [-1.0, f64::NAN, f64::INFINITY] {
            let g = Gains {
                c_ground: bad,
                ..DEFAULT_GAINS
            };
            assert!(g.validate().unwrap_err().contains("c_ground"));
        }
    }
}
