//! The one list of planners craneplan offers.

use crate::learning::features::Policy;

/// Every planner craneplan has. Serialised (CLI values, JSON `planner`) by [`Planner::name`].
#[derive(
    Clone,
    Copy,
    Debug,
    PartialEq,
    Eq,
    Hash,
    PartialOrd,
    Ord,
    serde::Serialize,
    serde::Deserialize,
    schemars::JsonSchema,
)]
#[serde(rename_all = "kebab-case")]
pub enum Planner {
    /// Stochastic via-point optimisation with CMA-ES.
    Vpsto,
    /// Augmented-Lagrangian iLQR run as MPC.
    Ilqr,
    /// The via-point network (imitates VP-STO): one call, spline, time scaling.
    VpstoNet,
    /// The control network (imitates iLQR-MPC): one call per step with the dynamics.
    OcNet,
    /// The via-point net's guess shortened by a short CMA-ES search from its via-points
    /// (small step size and population), validated, repaired where it fails; cold VP-STO
    /// if nothing passes the validation.
    VpstoHybrid,
    /// The control net's rollout to near the goal with a short AL-iLQR tail solved from
    /// it, validated; iLQR-MPC warm-started from the rollout, then cold iLQR-MPC, where
    /// that fails.
    OcHybrid,
}

impl Planner {
    pub const ALL: [Planner; 6] = [
        Planner::Vpsto,
        Planner::Ilqr,
        Planner::VpstoNet,
        Planner::OcNet,
        Planner::VpstoHybrid,
        Planner::OcHybrid,
    ];
    pub const EXPERTS: [Planner; 2] = [Planner::Vpsto, Planner::Ilqr];
    /// The machine names, in [`Planner::ALL`]'s order.
    pub const NAMES: [&'static str; 6] =
        ["vpsto", "ilqr", "vpsto-net", "oc-net", "vpsto-hybrid", "oc-hybrid"];
    /// The hybrids: a network's guess refined by its expert.
    pub const HYBRIDS: [Planner; 2] = [Planner::VpstoHybrid, Planner::OcHybrid];

    /// Machine name (CLI value, JSON `planner` key).
    pub fn name(self) -> &'static str {
        Self::NAMES[self as usize]
    }

    /// The planner called `name` ([`Planner::NAMES`]).
    pub fn from_name(name: &str) -> Option<Planner> {
        Self::NAMES.iter().position(|n| *n == name).map(|i| Self::ALL[i])
    }

    /// Human name.
    pub fn label(self) -> &'static str {
        match self {
            Planner::Vpsto => "VP-STO",
            Planner::Ilqr => "iLQR-MPC",
            Planner::VpstoNet => "via-point net",
            Planner::OcNet => "control net",
            Planner::VpstoHybrid => "VP-STO hybrid",
            Planner::OcHybrid => "iLQR hybrid",
        }
    }

    /// The network policy this planner runs, if it runs one.
    pub fn policy(self) -> Option<Policy> {
        match self {
            Planner::Vpsto | Planner::Ilqr => None,
            Planner::VpstoNet | Planner::VpstoHybrid => Some(Policy::ViaPoint),
            Planner::OcNet | Planner::OcHybrid => Some(Policy::Control),
        }
    }

    /// The expert a network imitates or a hybrid refines with (itself for an expert).
    pub fn expert(self) -> Planner {
        match self {
            Planner::Vpsto | Planner::VpstoNet | Planner::VpstoHybrid => Planner::Vpsto,
            Planner::Ilqr | Planner::OcNet | Planner::OcHybrid => Planner::Ilqr,
        }
    }

    /// A network's guess refined by its expert.
    pub fn is_hybrid(self) -> bool {
        Planner::HYBRIDS.contains(&self)
    }
}

impl std::fmt::Display for Planner {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

impl std::str::FromStr for Planner {
    type Err = String;

    fn from_str(s: &str) -> Result<Self, String> {
        Planner::from_name(s)
            .ok_or_else(|| format!("unknown planner {s:?}: one of {}", Planner::NAMES.join(", ")))
    }
}

#[cfg(test)]
mod tests {
    use super::Planner;

    #[test]
    fn names_round_trip_through_text_and_serde() {
        for p in Planner::ALL {
            assert_eq!(p.name().parse::<Planner>(), Ok(p));
            assert_eq!(serde_json::to_string(&p).unwrap(), format!("\"{}\"", p.name()));
        }
        assert!("vp-sto".parse::<Planner>().unwrap_err().contains("vpsto, ilqr"));
    }
}
