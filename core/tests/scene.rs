//! Scenario files and scene geometry: the shipped scenarios, TOML round trip, one test per
//! kind of invalid field (the error must name the field), and the geometry of SPEC §2.

use craneplan::model::Model;
use craneplan::scene::{
    BUILTIN_SCENARIOS, ObstacleKind, ObstacleShape, Obstacles, Scenario, ScenarioError, Scene, TREE_AREA_X,
    TREE_AREA_Y, TREE_HEIGHT, TREE_RADIUS, TRUCK_BOXES, WALL_CENTER_XY, WALL_HEIGHT_RANGE, WALL_SIZE_XY,
    WALL_TRAINING_HEIGHTS,
};

fn model() -> Model {
    Model::default_crane()
}

/// Validate, expecting an `Invalid` error on `field`; returns the message.
fn invalid_field(s: &Scenario, field: &str) -> String {
    match s.validate(&model()) {
        Err(e @ ScenarioError::Invalid { .. }) => {
            assert_eq!(e.field(), Some(field), "wrong field in: {e}");
            let msg = e.to_string();
            assert!(msg.contains(field), "message does not name {field}: {msg}");
            msg
        }
        other => panic!("expected an invalid `{field}`, got {other:?}"),
    }
}

fn parse_error(text: &str) -> (Option<usize>, String) {
    match Scenario::from_toml_str(text) {
        Err(e @ ScenarioError::Parse { .. }) => {
            let ScenarioError::Parse { line, .. } = &e else { unreachable!() };
            (*line, e.to_string())
        }
        other => panic!("expected a parse error, got {other:?}"),
    }
}

#[test]
fn shipped_scenarios_parse_and_validate() {
    let m = model();
    for name in BUILTIN_SCENARIOS {
        let s = Scenario::builtin(name).unwrap_or_else(|e| panic!("{name}: {e}"));
        s.validate(&m).unwrap_or_else(|e| panic!("{name}: {e}"));
        assert_eq!(s.name, name);
        // The files in assets/ are the embedded ones.
        let path = format!("{}/../assets/scenarios/{name}.toml", env!("CARGO_MANIFEST_DIR"));
        assert_eq!(Scenario::from_file(&path).unwrap(), s);
    }
    assert!(matches!(Scenario::builtin("forest"), Err(ScenarioError::UnknownBuiltin(_))));
    assert!(matches!(Scenario::from_file("/nonexistent/x.toml"), Err(ScenarioError::Io { .. })));
}

#[test]
fn toml_round_trip() {
    let mut cases: Vec<Scenario> = BUILTIN_SCENARIOS.iter().map(|n| Scenario::builtin(n).unwrap()).collect();
    let mut wall = Scenario::wall(1.25);
    wall.start_qa = Some([0.1, 0.4, -0.5, 0.3, 0.2]);
    wall.goal_qa = Some([1.4, 0.5, 0.2, 1.2, -0.7]);
    cases.push(wall);
    let mut trees = Scenario::trees([[0.3, 3.1], [5.9, 6.8]]);
    trees.goal_qa = Some([1.2, 0.3, 0.1, 2.0, 3.0]);
    cases.push(trees);
    for s in cases {
        let text = s.to_toml_string().unwrap();
        let back = Scenario::from_toml_str(&text).unwrap_or_else(|e| panic!("{e}\n{text}"));
        assert_eq!(back, s, "{text}");
    }
}

#[test]
fn file_format_example() {
    let text = r#"
        name = "my wall"
        goal_qa = [1.4, 0.5, 0.2, 1.2, 0.0]
        [obstacles]
        kind = "wall"
        height = 2.5
    "#;
    let s = Scenario::from_toml_str(text).unwrap();
    s.validate(&model()).unwrap();
    assert_eq!(s.obstacles, Obstacles::Wall { height: 2.5 });
    assert_eq!(s.start_qa, None);
    assert_eq!(s.start_qa_or_default(&model()), model().start_qa);
    assert_eq!(s.obstacle_parameters(), vec![2.5]);
    let t = Scenario::trees([[1.0, 3.0], [4.0, 5.0]]);
    assert_eq!(t.obstacle_parameters(), vec![1.0, 3.0, 4.0, 5.0]);
}

#[test]
fn toml_syntax_error_gives_the_line() {
    let (line, msg) = parse_error("name = \"x\"\n\n[obstacles]\nkind = \"wall\"\nheight = = 2\n");
    assert_eq!(line, Some(5), "{msg}");
    assert!(msg.contains("line 5"), "{msg}");
}

#[test]
fn unknown_keys_are_rejected_by_name() {
    let (line, msg) = parse_error("name = \"x\"\nhieght = 2.0\n[obstacles]\nkind = \"none\"\n");
    assert!(msg.contains("hieght"), "{msg}");
    assert_eq!(line, Some(2), "{msg}");
    let (_, msg) = parse_error("name = \"x\"\n[obstacles]\nkind = \"wall\"\nheight = 2.0\nwidth = 3.0\n");
    assert!(msg.contains("width"), "{msg}");
    let (_, msg) = parse_error("name = \"x\"\n[obstacles]\nkind = \"forest\"\n");
    assert!(msg.contains("forest") && msg.contains("trees"), "{msg}");
    // The obstacle kind without parameters refuses parameters too.
    let (line, msg) =
        parse_error("name = \"x\"\n[obstacles]\nkind = \"none\"\nthis_key_does_not_exist = 1\n");
    assert!(msg.contains("this_key_does_not_exist"), "{msg}");
    assert!(line.is_some(), "{msg}");
    // The shipped file with the key appended, as a user would edit it.
    let text = format!("{}this_key_does_not_exist = 1\n", include_str!("../../assets/scenarios/none.toml"));
    assert!(craneplan::scene::Scenario::from_toml_str(&text).is_err());
    // And it still reads and writes without the key.
    let sc = craneplan::scene::Scenario::builtin("none").unwrap();
    let back = craneplan::scene::Scenario::from_toml_str(&sc.to_toml_string().unwrap()).unwrap();
    assert_eq!(back, sc);
}

#[test]
fn wrong_types_and_lengths_are_rejected() {
    let (line, msg) = parse_error("name = \"x\"\ngoal_qa = [1.0, 2.0]\n[obstacles]\nkind = \"none\"\n");
    assert_eq!(line, Some(2), "{msg}");
    assert!(msg.contains("length 5") || msg.contains('5'), "{msg}");
    let (_, msg) = parse_error("name = \"x\"\n[obstacles]\nkind = \"wall\"\nheight = \"tall\"\n");
    assert!(msg.contains("height") || msg.contains("string"), "{msg}");
    let (_, msg) = parse_error("name = \"x\"\n");
    assert!(msg.contains("obstacles"), "{msg}");
}

#[test]
fn empty_name_is_rejected() {
    let mut s = Scenario::none();
    s.name = "  ".into();
    invalid_field(&s, "name");
}

#[test]
fn wall_height_out_of_range_is_rejected() {
    for h in [0.29, -1.0, 3.51, 10.0] {
        let msg = invalid_field(&Scenario::wall(h), "obstacles.height");
        assert!(msg.contains("0.3") && msg.contains("3.5"), "range missing: {msg}");
    }
    for h in [WALL_HEIGHT_RANGE[0], WALL_HEIGHT_RANGE[1]].into_iter().chain(WALL_TRAINING_HEIGHTS) {
        Scenario::wall(h).validate(&model()).unwrap();
    }
}

#[test]
fn non_finite_values_are_rejected() {
    // TOML has nan and inf literals.
    let s = Scenario::from_toml_str("name = \"x\"\n[obstacles]\nkind = \"wall\"\nheight = nan\n").unwrap();
    invalid_field(&s, "obstacles.height");
    invalid_field(&Scenario::wall(f64::INFINITY), "obstacles.height");
    invalid_field(&Scenario::trees([[f64::NAN, 3.0], [4.0, 5.0]]), "obstacles.positions[0]");
    invalid_field(&Scenario::trees([[1.0, 3.0], [4.0, f64::NEG_INFINITY]]), "obstacles.positions[1]");
    let mut s = Scenario::none();
    s.goal_qa = Some([0.0, f64::NAN, 0.0, 0.0, 0.0]);
    invalid_field(&s, "goal_qa[1]");
}

#[test]
fn tree_outside_the_area_is_rejected() {
    for p in [[-1.5, 4.0], [7.0, 4.0], [2.0, 7.5], [2.0, 100.0], [-30.0, 3.0]] {
        let msg = invalid_field(&Scenario::trees([[1.0, 3.0], p]), "obstacles.positions[1]");
        assert!(
            msg.contains("-1") && msg.contains("6.5") && msg.contains("2.5") && msg.contains('7'),
            "{msg}"
        );
    }
    // Corners of the area are valid.
    let [x0, x1] = TREE_AREA_X;
    let [y0, y1] = TREE_AREA_Y;
    Scenario::trees([[x0, y0], [x1, y1]]).validate(&model()).unwrap();
    Scenario::trees([[x1, y0], [x0, y1]]).validate(&model()).unwrap();
}

#[test]
fn overlapping_trees_are_rejected() {
    let msg = invalid_field(&Scenario::trees([[2.0, 4.0], [2.9, 4.2]]), "obstacles.positions");
    assert!(msg.contains("overlap") && msg.contains('1'), "{msg}");
    // Exactly touching (centre distance = 2 r) is allowed.
    Scenario::trees([[2.0, 4.0], [3.0, 4.0]]).validate(&model()).unwrap();
}

#[test]
fn tree_on_the_truck_is_rejected() {
    // Bed footprint: x in [0.44, 6.44], y in [-1.65, 0.95].
    let msg = invalid_field(&Scenario::trees([[3.0, 0.0], [4.0, 5.0]]), "obstacles.positions[0]");
    assert!(msg.contains("truck"), "{msg}");
    // Circle vs box footprint, not centre in box: 0.4 m beside the stake wall still overlaps.
    let msg = invalid_field(&Scenario::trees([[1.0, 5.0], [3.0, 1.4]]), "obstacles.positions[1]");
    assert!(msg.contains("truck"), "{msg}");
}

#[test]
fn wrong_number_of_trees_is_rejected() {
    for n in [0, 1, 3] {
        let positions = (0..n).map(|i| [1.0 + 2.0 * i as f64, 4.0]).collect();
        let s = Scenario { obstacles: Obstacles::Trees { positions }, ..Scenario::none() };
        let msg = invalid_field(&s, "obstacles.positions");
        assert!(msg.contains('2'), "{msg}");
    }
}

#[test]
fn start_and_goal_outside_the_joint_limits_are_rejected() {
    let m = model();
    let names = ["q1", "q2", "q3", "q4", "q7"];
    let natural = [0, 1, 2, 3, 6];
    for (field, is_goal) in [("goal_qa", true), ("start_qa", false)] {
        for i in 0..5 {
            for beyond in
                [m.limits.position_lower[natural[i]] - 0.01, m.limits.position_upper[natural[i]] + 0.01]
            {
                let mut qa = [0.0, 0.5, 0.0, 0.5, 0.0];
                qa[i] = beyond;
                let mut s = Scenario::none();
                if is_goal {
                    s.goal_qa = Some(qa);
                } else {
                    s.start_qa = Some(qa);
                }
                let msg = invalid_field(&s, &format!("{field}[{i}]"));
                assert!(msg.contains(names[i]) && msg.contains("limits"), "{msg}");
                let lo = m.limits.position_lower[natural[i]];
                assert!(msg.contains(&format!("{lo}")), "range missing: {msg}");
            }
        }
    }
}

#[test]
fn scene_geometry() {
    // Truck only: the 7 named boxes of SPEC §2, in order, axis aligned.
    let none = Scene::truck_only();
    assert_eq!(none, Scenario::none().scene());
    assert_eq!(none.obstacles.len(), 7);
    for (o, b) in none.obstacles.iter().zip(TRUCK_BOXES) {
        assert_eq!(o.name, b.name);
        assert_eq!(o.kind, ObstacleKind::Truck);
        let (lo, hi) = o.aabb();
        for i in 0..3 {
            assert!((hi[i] - lo[i] - b.size[i]).abs() < 1e-12);
            assert!((0.5 * (hi[i] + lo[i]) - b.center[i]).abs() < 1e-12);
        }
    }
    let names: Vec<_> = none.obstacles.iter().map(|o| o.name.as_str()).collect();
    assert_eq!(
        names,
        [
            "cab",
            "bed",
            "left_stake_wall",
            "right_stake_wall",
            "headboard",
            "outrigger_beam",
            "crane_pedestal"
        ]
    );
    // The pedestal's top is the crane base K0 at 1.66 m.
    assert!((none.obstacles[6].aabb().1.z - 1.66).abs() < 1e-12);

    // Wall: on the ground, at its place, of the given height.
    let wall = Scenario::wall(1.5).scene();
    assert_eq!(wall.obstacles.len(), 8);
    let w = &wall.obstacles[7];
    assert_eq!((w.name.as_str(), w.kind), ("wall", ObstacleKind::Wall));
    let (lo, hi) = w.aabb();
    assert!((lo.z).abs() < 1e-12 && (hi.z - 1.5).abs() < 1e-12);
    assert!((hi.x - lo.x - WALL_SIZE_XY[0]).abs() < 1e-12 && (hi.y - lo.y - WALL_SIZE_XY[1]).abs() < 1e-12);
    assert!((0.5 * (lo.x + hi.x) - WALL_CENTER_XY[0]).abs() < 1e-12);
    assert!((0.5 * (lo.y + hi.y) - WALL_CENTER_XY[1]).abs() < 1e-12);
    // It stands clear of the truck (+y side).
    let truck_max_y = none.obstacles.iter().map(|o| o.aabb().1.y).fold(f64::MIN, f64::max);
    assert!(lo.y > truck_max_y);

    // Trees: two vertical cylinders on the ground at their positions, then the ground.
    let trees = Scenario::trees([[1.0, 3.0], [4.0, 6.0]]).scene();
    assert_eq!(trees.obstacles.len(), 10);
    for (o, xy) in trees.obstacles[7..9].iter().zip([[1.0, 3.0], [4.0, 6.0]]) {
        assert_eq!(o.kind, ObstacleKind::Tree);
        assert_eq!(o.shape, ObstacleShape::Cylinder { radius: TREE_RADIUS, half_height: TREE_HEIGHT / 2.0 });
        let (lo, hi) = o.aabb();
        assert!(lo.z.abs() < 1e-12 && (hi.z - TREE_HEIGHT).abs() < 1e-12, "{lo} {hi}");
        assert!((hi.x - lo.x - 2.0 * TREE_RADIUS).abs() < 1e-12);
        assert!((0.5 * (lo.x + hi.x) - xy[0]).abs() < 1e-12 && (0.5 * (lo.y + hi.y) - xy[1]).abs() < 1e-12);
        assert!((o.volume() - std::f64::consts::PI * 0.25 * 7.0).abs() < 1e-12);
    }
    let g = &trees.obstacles[9];
    assert_eq!((g.name.as_str(), g.kind), ("ground", ObstacleKind::Ground));
    let (lo, hi) = g.aabb();
    assert_eq!(hi.z, 0.0);
    assert!(lo.z.is_infinite() && lo.x.is_infinite() && hi.x.is_infinite());
    assert_eq!(trees.obstacle_id("tree2"), Some(8));
}
