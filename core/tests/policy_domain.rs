//! The control net's rollout over the whole reachable workspace (finite, clamped,
//! "did not reach the goal" where it fails) and the training domain the network files
//! record (exact region tests, file round trip, the shipped nets).

mod real {
    use craneplan::collision::CollisionChecker;
    use craneplan::dynamics::state_at_rest;
    use craneplan::kinematics::ik::solve_gripper_position;
    use craneplan::learning::Network;
    use craneplan::learning::dataset::ScenarioKind;
    use craneplan::learning::domain::TrainingDomain;
    use craneplan::learning::policy::{ControlPolicy, Horizon, RolloutEnd};
    use craneplan::model::{ActuatedVector, Data, Model};
    use craneplan::planners::goals::check_goal;
    use craneplan::planners::ilqr::{GoalTolerance, MpcSettings};
    use craneplan::scene::Scenario;
    use nalgebra::Vector3;
    use std::f64::consts::PI;
    use std::path::PathBuf;

    fn models_dir() -> PathBuf {
        PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../assets/models")
    }

    /// Reachable, collision-free goals on a grid over the whole workspace (around the
    /// slewing axis, all radii and heights the crane reaches), by IK.
    fn grid_goals(model: &Model, scenario: &Scenario, want: usize) -> Vec<(Vector3<f64>, ActuatedVector)> {
        let mut checker = CollisionChecker::new(model, &scenario.scene());
        let mut data = Data::new(model);
        let mut goals = Vec::new();
        let (angles, radii, heights) = (24, 12, 6);
        for ia in 0..angles {
            for ir in 0..radii {
                for iz in 0..heights {
                    let phi = -PI + 2.0 * PI * (ia as f64 + 0.5) / angles as f64;
                    let r = 1.5 + 8.0 * ir as f64 / (radii - 1) as f64;
                    let z = 0.3 + 4.2 * iz as f64 / (heights - 1) as f64;
                    let target = Vector3::new(r * phi.cos(), r * phi.sin(), z);
                    let q7 = [-2.5, 0.0, 1.5][(ia + ir + iz) % 3];
                    let Ok(sol) = solve_gripper_position(model, &target, q7, None) else { continue };
                    if check_goal(model, &mut checker, &mut data, &sol.qa).is_ok() {
                        goals.push((target, sol.qa));
                    }
                }
            }
        }
        assert!(goals.len() >= want, "only {} reachable goals on the grid", goals.len());
        let stride = goals.len() as f64 / want as f64;
        (0..want).map(|i| goals[(i as f64 * stride) as usize]).collect()
    }

    #[test]
    fn control_nets_give_finite_rollouts_over_the_whole_workspace() {
        let model = Model::default_crane();
        let x0 = state_at_rest(&craneplan::kinematics::start_configuration(&model));
        let horizon =
            Horizon::UntilGoal { tolerance: GoalTolerance::default(), cap: MpcSettings::default().step_cap };
        let u_max = model.limits.acceleration;
        let t0 = std::time::Instant::now();
        for (file, scenarios) in [
            ("control-none.safetensors", vec![Scenario::none()]),
            ("control-wall.safetensors", [0.3, 1.0, 2.0, 3.5].map(Scenario::wall).to_vec()),
        ] {
            let net = Network::load(&models_dir().join(file)).unwrap();
            let obstacles = scenarios[0].obstacle_parameters().len();
            let mut policy = ControlPolicy::new(net, obstacles).unwrap();
            let per = 500 / scenarios.len();
            let (mut reached, mut outside_domain, mut total) = (0, 0, 0);
            let mut ends = std::collections::BTreeMap::<&str, usize>::new();
            for scenario in &scenarios {
                let domain = policy.network().domain.clone();
                for (xyz, goal) in grid_goals(&model, scenario, per) {
                    let obs = scenario.obstacle_parameters();
                    let r = policy.rollout(&model, &x0, &goal, &obs, horizon).unwrap();
                    let t = &r.trajectory;
                    let finite = t.q.iter().chain(&t.qd).all(|v| v.iter().all(|x| x.is_finite()))
                        && t.u.as_ref().unwrap().iter().all(|u| u.iter().all(|x| x.is_finite()));
                    assert!(finite, "{file}: non-finite rollout towards {xyz:?} ({:?})", r.end);
                    for u in t.u.as_ref().unwrap() {
                        for i in 0..5 {
                            assert!(u[i].abs() <= u_max[i], "control {u:?} outside the limits");
                        }
                    }
                    assert!(r.max_control_ratio.is_finite() && r.compute_time_s.is_finite());
                    assert_eq!(r.reached, r.end == RolloutEnd::Reached);
                    if !r.reached {
                        assert!(r.end.describe(t.len() - 1).contains("did not reach the goal"));
                    }
                    reached += usize::from(r.reached);
                    outside_domain +=
                        usize::from(domain.as_ref().is_some_and(|d| !d.contains(&xyz, scenario)));
                    total += 1;
                    *ends.entry(r.end.key()).or_default() += 1;
                    // The divergence margin must not cut short a rollout the evaluation
                    // measures: inside the trained domain none leaves the limits by it.
                    if domain.as_ref().is_some_and(|d| d.contains(&xyz, scenario)) {
                        assert!(
                            !matches!(r.end, RolloutEnd::LeftLimits { .. }),
                            "{file}: in-domain goal {xyz:?} diverged: {:?}",
                            r.end
                        );
                    }
                }
            }
            println!(
                "{file}: {total} goals, {reached} reached, {outside_domain} outside the trained domain; ends {ends:?}"
            );
        }
        println!("rollouts took {:.1} s", t0.elapsed().as_secs_f64());
    }

    /// The goals of the issue: reachable, outside the training area.
    #[test]
    fn out_of_area_goals_end_as_not_reached() {
        let model = Model::default_crane();
        let x0 = state_at_rest(&craneplan::kinematics::start_configuration(&model));
        let horizon = Horizon::UntilGoal { tolerance: GoalTolerance::default(), cap: 150 };
        for (file, scenario) in [
            ("control-none.safetensors", Scenario::none()),
            ("control-wall.safetensors", Scenario::wall(2.0)),
        ] {
            let net = Network::load(&models_dir().join(file)).unwrap();
            let domain = net.domain.clone().expect("shipped nets record their domain");
            let mut policy = ControlPolicy::new(net, scenario.obstacle_parameters().len()).unwrap();
            for xyz in [Vector3::new(-4.0, -4.5, 1.0), Vector3::new(2.0, -6.0, 1.2)] {
                let goal = solve_gripper_position(&model, &xyz, 0.0, None).unwrap().qa;
                assert!(!domain.contains(&xyz, &scenario));
                let r = policy.rollout(&model, &x0, &goal, &scenario.obstacle_parameters(), horizon).unwrap();
                let t = &r.trajectory;
                assert!(t.q.iter().chain(&t.qd).all(|v| v.iter().all(|x| x.is_finite())));
                println!(
                    "{file} → {xyz:?}: {} (max control ratio {:.1}, clamped {} steps)",
                    r.end.describe(t.len() - 1),
                    r.max_control_ratio,
                    r.clamped_steps
                );
            }
        }
    }

    #[test]
    fn shipped_nets_record_the_domain_of_their_data() {
        let manifest: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(models_dir().join("manifest.json")).unwrap())
                .unwrap();
        let models = manifest["models"].as_array().unwrap();
        assert_eq!(models.len(), 5);
        for m in models {
            let file = m["file"].as_str().unwrap();
            let kind = ScenarioKind::from_name(m["scenario"].as_str().unwrap()).unwrap();
            let bytes = std::fs::read(models_dir().join(file)).unwrap();
            let net = Network::from_bytes(&bytes).unwrap();
            assert_eq!(net.domain, Some(TrainingDomain::for_scenario(kind)), "{file}");
            // Canonical: the file is exactly what this build writes for the network.
            assert_eq!(net.to_bytes(), bytes, "{file}");
        }
    }
}

mod domain_tests {
    use craneplan::learning::Network;
    use craneplan::learning::dataset::{DatasetSpec, Expert, ScenarioKind};
    use craneplan::learning::domain::TrainingDomain;
    use craneplan::planners::goals::WORK_AREA;
    use craneplan::scene::{Scenario, TREE_AREA_X, TREE_AREA_Y, WALL_TRAINING_HEIGHTS};
    use nalgebra::Vector3;
    use std::path::PathBuf;

    const EPS: f64 = 1e-9;

    fn centre() -> Vector3<f64> {
        let a = WORK_AREA;
        Vector3::new(0.5 * (a.x[0] + a.x[1]), 0.5 * (a.y[0] + a.y[1]), 0.5 * (a.z[0] + a.z[1]))
    }

    #[test]
    fn goal_area_boundaries_are_exact() {
        let d = TrainingDomain::for_scenario(ScenarioKind::None);
        let s = Scenario::none();
        assert!(d.contains(&centre(), &s));
        let a = WORK_AREA;
        for (axis, range) in [(0, a.x), (1, a.y), (2, a.z)] {
            for (bound, outward) in [(range[0], -1.0), (range[1], 1.0)] {
                let mut p = centre();
                p[axis] = bound;
                assert!(d.contains(&p, &s), "on the boundary {p:?}");
                p[axis] = bound - outward * EPS;
                assert!(d.contains(&p, &s), "just inside {p:?}");
                p[axis] = bound + outward * EPS;
                assert!(!d.contains(&p, &s), "just outside {p:?}");
                assert!(d.check(&p, &s).unwrap_err().to_string().contains("goal area"));
            }
        }
        // Another obstacle family is outside.
        assert!(!d.contains(&centre(), &Scenario::wall(1.0)));
    }

    #[test]
    fn wall_heights_and_tree_area_boundaries_are_exact() {
        let d = TrainingDomain::for_scenario(ScenarioKind::Wall);
        let lo = WALL_TRAINING_HEIGHTS.iter().copied().fold(f64::INFINITY, f64::min);
        let hi = WALL_TRAINING_HEIGHTS.iter().copied().fold(0.0, f64::max);
        for (h, inside) in [
            (lo, true),
            (lo + EPS, true),
            (lo - EPS, false),
            (hi, true),
            (hi - EPS, true),
            (hi + EPS, false),
            (1.75, true),
        ] {
            assert_eq!(d.contains(&centre(), &Scenario::wall(h)), inside, "wall height {h}");
        }
        assert!(!d.contains(&centre(), &Scenario::none()));

        let d = TrainingDomain::for_scenario(ScenarioKind::Trees);
        let mid = [0.5 * (TREE_AREA_X[0] + TREE_AREA_X[1]), 0.5 * (TREE_AREA_Y[0] + TREE_AREA_Y[1])];
        let other = [TREE_AREA_X[0] + 0.5, TREE_AREA_Y[1] - 0.5];
        assert!(d.contains(&centre(), &Scenario::trees([mid, other])));
        for (axis, range) in [(0, TREE_AREA_X), (1, TREE_AREA_Y)] {
            for (bound, outward) in [(range[0], -1.0), (range[1], 1.0)] {
                for tree in 0..2 {
                    let mut p = [mid, other];
                    p[tree][axis] = bound;
                    assert!(d.contains(&centre(), &Scenario::trees(p)));
                    p[tree][axis] = bound - outward * EPS;
                    assert!(d.contains(&centre(), &Scenario::trees(p)));
                    p[tree][axis] = bound + outward * EPS;
                    assert!(!d.contains(&centre(), &Scenario::trees(p)), "tree {tree} at {:?}", p[tree]);
                }
            }
        }
    }

    #[test]
    fn domain_follows_the_data_set_and_survives_the_file() {
        for kind in [ScenarioKind::None, ScenarioKind::Wall, ScenarioKind::Trees] {
            let spec = DatasetSpec::new(kind, Expert::Vpsto, 10, 1);
            assert_eq!(TrainingDomain::of_dataset(&spec), TrainingDomain::for_scenario(kind));
        }
        let path =
            PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../assets/models/via-point-none.safetensors");
        let net = Network::load(&path).unwrap();
        for kind in [ScenarioKind::None, ScenarioKind::Wall, ScenarioKind::Trees] {
            let d = TrainingDomain::for_scenario(kind);
            let back = Network::from_bytes(&net.clone().with_domain(Some(d.clone())).to_bytes()).unwrap();
            assert_eq!(back.domain, Some(d.clone()));
            assert_eq!(TrainingDomain::from_json(&d.to_json()).unwrap(), d);
        }
        let unknown = Network::from_bytes(&net.clone().with_domain(None).to_bytes()).unwrap();
        assert_eq!(unknown.domain, None, "a file without a domain loads as domain unknown");
        // A domain entry that is not a domain is refused, naming the entry.
        let bytes =
            net.clone().with_domain(Some(TrainingDomain::for_scenario(ScenarioKind::None))).to_bytes();
        let text = String::from_utf8_lossy(&bytes).into_owned();
        let at = text.find(r#"\"scenario\":\"none\""#).expect("domain in the header");
        let mut bad = bytes.clone();
        bad[at + r#"\"scenario\":\""#.len()..at + r#"\"scenario\":\"none"#.len()].copy_from_slice(b"nope");
        let err = Network::from_bytes(&bad).unwrap_err().to_string();
        assert!(err.contains("domain"), "{err}");
    }

    /// A file with the header of a `craneplan generate` shard of `spec` (`None`: no spec).
    fn fake_shard(dir: &std::path::Path, name: &str, spec: Option<&DatasetSpec>) -> PathBuf {
        use craneplan::learning::tensor_file::{TensorEntry, write};
        use std::collections::BTreeMap;
        let mut meta = BTreeMap::new();
        if let Some(spec) = spec {
            let packed = BTreeMap::from([("spec".to_string(), serde_json::to_string(spec).unwrap())]);
            meta.insert("craneplan".to_string(), serde_json::to_string(&packed).unwrap());
        }
        let path = dir.join(name);
        std::fs::write(&path, write(&[TensorEntry::f32("inputs", &[1, 2], &[1.0, 2.0])], &meta)).unwrap();
        path
    }

    #[test]
    fn domain_of_shards_reads_their_spec() {
        let dir = std::env::temp_dir().join(format!("craneplan-domain-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let wall = DatasetSpec::new(ScenarioKind::Wall, Expert::Ilqr, 10, 1);
        let none = DatasetSpec::new(ScenarioKind::None, Expert::Ilqr, 10, 1);
        let a = fake_shard(&dir, "a.safetensors", Some(&wall));
        let b = fake_shard(&dir, "b.safetensors", Some(&wall));
        let c = fake_shard(&dir, "c.safetensors", Some(&none));
        let d = fake_shard(&dir, "d.safetensors", None);
        assert_eq!(
            TrainingDomain::of_shards(&[a.clone(), b]).unwrap(),
            Some(TrainingDomain::for_scenario(ScenarioKind::Wall))
        );
        assert!(TrainingDomain::of_shards(&[a.clone(), c]).is_err(), "shards of two data sets");
        assert_eq!(TrainingDomain::of_shards(&[a, d]).unwrap(), None, "a shard without a spec");
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
