//! Seeded results pinned to the bits the planners gave before the planning API and the
//! module splits (recorded with the code of commit 6916b35): through `planning::plan`,
//! VP-STO on a sampled goal gives the same duration, cost, generations, via-points and
//! samples, so data sets and figures made before still regenerate identically.

use craneplan::model::Model;
use craneplan::planners::RunControl;
use craneplan::planners::goals::GoalSampler;
use craneplan::planning::{NetworkChoice, PlanDetails, Planner, PlannerSettings, Problem, plan};
use craneplan::scene::Scenario;

/// FNV-1a over the little-endian bytes of each value.
struct Fnv(u64);

impl Fnv {
    fn new() -> Self {
        Fnv(0xcbf2_9ce4_8422_2325)
    }
    fn u(&mut self, x: u64) {
        for b in x.to_le_bytes() {
            self.0 = (self.0 ^ u64::from(b)).wrapping_mul(0x100_0000_01b3);
        }
    }
    fn f(&mut self, x: f64) {
        self.u(x.to_bits());
    }
}

#[test]
fn seeded_vpsto_plans_are_the_recorded_bits() {
    let model = Model::default_crane();
    // (scenario, recorded fingerprint, recorded T)
    let cases = [
        (Scenario::none(), 0xda74_71e3_be5a_52f5_u64, 6.150676103736843),
        (Scenario::wall(3.0), 0x80b9_c734_27ab_5da5_u64, 7.885757643599885),
    ];
    for (scenario, fingerprint, duration) in cases {
        let goal = GoalSampler::new(&model, &scenario.scene(), 7).sample().unwrap();
        let name = scenario.name.clone();
        let problem = Problem::new(&model, scenario, None, goal).unwrap();
        for parallel in [false, true] {
            let mut settings = PlannerSettings::default();
            settings.vpsto.parallel = parallel;
            let o = plan(
                &model,
                Planner::Vpsto,
                &problem,
                &settings,
                NetworkChoice::Shipped,
                &RunControl::default(),
            )
            .unwrap();
            let PlanDetails::Vpsto { duration: t, cost, iterations, .. } = o.details else {
                panic!("VP-STO details")
            };
            let mut h = Fnv::new();
            h.f(t);
            h.f(cost);
            h.u(iterations as u64);
            for v in o.via_points.as_deref().unwrap() {
                v.iter().for_each(|&x| h.f(x));
            }
            for q in &o.trajectory.q {
                q.iter().for_each(|&x| h.f(x));
            }
            assert_eq!(t, duration, "{name}, parallel {parallel}: T");
            assert_eq!(h.0, fingerprint, "{name}, parallel {parallel}: fingerprint {:016x}", h.0);
        }
    }
}
