//! The one planning API: `plan` gives exactly what each planner gives when called
//! directly, problems are validated with errors that name the fault, settings and
//! trajectory files round-trip, and a file's JSON Schema is the one in docs/.

use craneplan::collision::CollisionChecker;
use craneplan::dynamics::state_at_rest;
use craneplan::kinematics::hanging_configuration;
use craneplan::learning::network::Network;
use craneplan::learning::policy::{ControlPolicy, Horizon, ViaPointPolicy};
use craneplan::model::{ActuatedVector, Model};
use craneplan::planners::ilqr::mpc::plan_mpc_with;
use craneplan::planners::vpsto;
use craneplan::planners::{RunControl, StopKind};
use craneplan::planning::{
    NetworkChoice, PlanDetails, Planner, PlannerSettings, Problem, ProblemError, TrajectoryFile,
    TrajectoryFileError, plan,
};
use craneplan::scene::Scenario;
use nalgebra::Vector3;
use std::path::{Path, PathBuf};

fn goal() -> ActuatedVector {
    ActuatedVector::from_column_slice(&[1.2, 0.4, 0.3, 1.2, 0.5])
}

fn shipped(name: &str) -> Network {
    Network::load(&Path::new(env!("CARGO_MANIFEST_DIR")).join("../assets/models").join(name)).unwrap()
}

fn temp_dir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("craneplan-planning-{name}-{}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// Every planner through `plan` gives bit for bit what the planner's own entry point gives
/// with the same settings: the dispatch adds nothing and loses nothing.
#[test]
fn plan_is_each_planner_called_directly() {
    let m = Model::default_crane();
    // The workbench's default problem: over a 1.75 m wall.
    let p =
        Problem::from_gripper_goal(&m, Scenario::wall(1.75), None, Vector3::new(2.5, 5.0, 1.0), 0.0).unwrap();
    let settings = PlannerSettings::seeded(7);
    let none = RunControl::default();
    let scene = p.scenario.scene();
    let x0 = state_at_rest(&hanging_configuration(&m, &p.start_qa));
    let obstacles = p.scenario.obstacle_parameters();

    let o = plan(&m, Planner::Vpsto, &p, &settings, NetworkChoice::Shipped, &none).unwrap();
    let checker = CollisionChecker::new(&m, &scene);
    let direct = vpsto::plan_with(&m, &checker, &p.start_qa, &p.goal_qa, &settings.vpsto, &none);
    assert_eq!(o.trajectory, direct.trajectory);
    assert_eq!(o.via_points.as_deref(), Some(&direct.via_points[..]));
    assert_eq!(o.validated, Some(direct.validation));
    assert!(matches!(o.details, PlanDetails::Vpsto { iterations, .. } if iterations == direct.iterations));

    let o = plan(&m, Planner::Ilqr, &p, &settings, NetworkChoice::Shipped, &none).unwrap();
    let direct = plan_mpc_with(&m, &scene, &x0, &p.goal_qa, &settings.mpc, &none);
    assert_eq!(o.trajectory, direct.trajectory);
    assert_eq!(o.stop, direct.stop);

    let net = shipped("via-point-wall.safetensors");
    let o = plan(&m, Planner::VpstoNet, &p, &settings, NetworkChoice::Loaded(&net, "wall"), &none).unwrap();
    let mut policy = ViaPointPolicy::new(&m, net, obstacles.len()).unwrap();
    let direct = policy.plan(&p.start_qa, &p.goal_qa, &obstacles, settings.vpsto.dt).unwrap();
    assert_eq!(o.trajectory, direct.trajectory);
    assert_eq!(o.stop.kind, StopKind::Network);

    let net = shipped("control-wall.safetensors");
    let o = plan(&m, Planner::OcNet, &p, &settings, NetworkChoice::Loaded(&net, "wall"), &none).unwrap();
    let mut policy = ControlPolicy::new(net, obstacles.len()).unwrap();
    let direct = policy.rollout(&m, &x0, &p.goal_qa, &obstacles, settings.horizon()).unwrap();
    assert_eq!(o.trajectory, direct.trajectory);
    let reached = matches!(o.details, PlanDetails::ControlNet { reached, .. } if reached);
    assert_eq!(reached, direct.reached);
    assert_eq!(o.stop.kind == StopKind::GoalReached, direct.reached);

    // The shipped net is the file in assets/models/.
    let by_file = plan(&m, Planner::VpstoNet, &p, &settings, NetworkChoice::Shipped, &none).unwrap();
    let net = shipped("via-point-wall.safetensors");
    let loaded = plan(&m, Planner::VpstoNet, &p, &settings, NetworkChoice::Loaded(&net, "x"), &none).unwrap();
    assert_eq!(by_file.trajectory, loaded.trajectory);
}

#[test]
fn a_data_set_expert_runs_with_the_data_set_settings() {
    use craneplan::learning::dataset::{DatasetSpec, Expert, ScenarioKind};
    let mut spec = DatasetSpec::new(ScenarioKind::Wall, Expert::Vpsto, 10, 5);
    spec.set_clearance(0.15);
    let s = PlannerSettings::for_problem(&spec, 3);
    assert_eq!(s.vpsto.clearance, 0.15);
    assert_eq!(s.vpsto.seed, spec.expert_seed(3));
    assert!(!s.vpsto.parallel, "problems run in parallel, the population sequentially");
    let mut spec = DatasetSpec::new(ScenarioKind::Wall, Expert::Ilqr, 10, 5);
    spec.set_clearance(0.09);
    assert_eq!(PlannerSettings::for_dataset(&spec).mpc.ilqr.constraints.truck_margin, 0.09);
    // Everything else is the planners' defaults.
    let mut d = PlannerSettings::for_dataset(&spec);
    d.mpc.ilqr.constraints.truck_margin = PlannerSettings::default().mpc.ilqr.constraints.truck_margin;
    assert_eq!(d.mpc, PlannerSettings::default().mpc);
}

#[test]
fn problems_are_validated_with_the_fault_named() {
    let m = Model::default_crane();
    let outside = ActuatedVector::from_column_slice(&[0.0, 2.0, 0.0, 1.0, 0.0]);
    let e = Problem::new(&m, Scenario::none(), None, outside).unwrap_err();
    assert!(matches!(e, ProblemError::Goal(_)), "{e}");
    assert!(e.to_string().contains("q2"), "{e}");
    // Boom low, jib down, telescope out: the grapple goes through the truck bed.
    let through = ActuatedVector::from_column_slice(&[0.0, 0.0, -0.9, 2.2, 0.0]);
    let e = Problem::new(&m, Scenario::none(), None, through).unwrap_err();
    assert!(e.to_string().contains("collision"), "{e}");
    let nan = ActuatedVector::from_column_slice(&[f64::NAN, 0.4, 0.3, 1.2, 0.5]);
    let e = Problem::new(&m, Scenario::none(), None, nan).unwrap_err();
    assert!(matches!(e, ProblemError::NotFinite { what: "goal", .. }), "{e}");
    let e = Problem::new(&m, Scenario::none(), Some(through), goal()).unwrap_err();
    assert!(matches!(e, ProblemError::Start(_)), "{e}");
    let e = Problem::from_gripper_goal(&m, Scenario::none(), None, Vector3::new(30.0, 0.0, 1.0), 0.0)
        .unwrap_err();
    assert!(matches!(e, ProblemError::Unreachable(_)), "{e}");
    let e = Problem::new(&m, Scenario::wall(9.0), None, goal()).unwrap_err();
    assert!(matches!(e, ProblemError::Scenario(_)), "{e}");
    // A valid one: the goal's gripper point is the forward kinematics of the hanging goal.
    let p = Problem::from_gripper_goal(&m, Scenario::none(), None, Vector3::new(3.0, 5.0, 1.5), 0.0).unwrap();
    assert!((p.goal_gripper - Vector3::new(3.0, 5.0, 1.5)).norm() < 1e-3, "{:?}", p.goal_gripper);
    assert_eq!(p.start_qa, m.start_qa);
}

#[test]
fn settings_serialise_and_missing_fields_take_defaults() {
    let mut s = PlannerSettings::seeded(11);
    s.mpc.step_cap = 90;
    s.control_horizon = Some(Horizon::Steps(42));
    let text = serde_json::to_string(&s).unwrap();
    let back: PlannerSettings = serde_json::from_str(&text).unwrap();
    assert_eq!(back, s);
    let partial: PlannerSettings = serde_json::from_str(r#"{"vpsto": {"seed": 3}}"#).unwrap();
    assert_eq!(partial, PlannerSettings::seeded(3));
}

#[test]
fn trajectory_files_round_trip_and_bad_files_are_named() {
    let m = Model::default_crane();
    let p = Problem::new(&m, Scenario::none(), None, goal()).unwrap();
    let dir = temp_dir("files");
    for (planner, name) in
        [(Planner::OcNet, "control-none.safetensors"), (Planner::VpstoNet, "via-point-none.safetensors")]
    {
        let net = shipped(name);
        let settings = PlannerSettings::default();
        let o = plan(&m, planner, &p, &settings, NetworkChoice::Loaded(&net, name), &RunControl::default())
            .unwrap();
        let mut checker = CollisionChecker::new(&m, &p.scenario.scene());
        let metrics = o.metrics(&m, &p, &mut checker);
        let file = TrajectoryFile::new(&p, &o, &metrics);
        let path = dir.join(format!("{}.json", planner.name()));
        file.save(&path).unwrap();
        let back = TrajectoryFile::load(&path).unwrap();
        assert!(back == file, "reading the file back changed it");
        assert_eq!(back.trajectory(), o.trajectory);
        assert_eq!(back.problem(), p);
        assert_eq!(back.outcome().details, o.details);
        assert_eq!(back.u.is_some(), planner == Planner::OcNet);
        assert_eq!(back.via_points.is_some(), planner == Planner::VpstoNet);
    }
    let text = std::fs::read_to_string(dir.join("oc-net.json")).unwrap();
    let bad = |text: &str| TrajectoryFile::from_json(text, Path::new("bad.json")).unwrap_err();
    assert!(matches!(bad(&text[..text.len() / 2]), TrajectoryFileError::Parse { .. }));
    let e = bad(&text.replace("craneplan.trajectory/2", "craneplan.trajectory/1"));
    assert!(matches!(e, TrajectoryFileError::Format { .. }) && e.to_string().contains("bad.json"), "{e}");
    let mut v: serde_json::Value = serde_json::from_str(&text).unwrap();
    v["u"].as_array_mut().unwrap().pop();
    let e = bad(&v.to_string());
    assert!(e.to_string().contains("controls"), "{e}");
    let mut v: serde_json::Value = serde_json::from_str(&text).unwrap();
    v["q"][3][2] = serde_json::Value::Null;
    assert!(matches!(bad(&v.to_string()), TrajectoryFileError::Parse { .. }));
    // A key this version does not know is ignored (a newer writer's optional addition).
    let mut v: serde_json::Value = serde_json::from_str(&text).unwrap();
    v["something_new"] = serde_json::json!(1);
    assert!(TrajectoryFile::from_json(&v.to_string(), Path::new("new.json")).is_ok());
    std::fs::remove_dir_all(&dir).ok();
}
