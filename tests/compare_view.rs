//! The viewer layout of a comparison (`scene compare`), read back from the recording: the
//! blueprint comes ahead of the runs' data (a viewer that meets the data first builds its
//! automatic layout), every view overlays the same quantity from every run, every query
//! names entities the recording holds, and each run has one colour in every view; and the
//! single-run layout's views of the tool's entity.

mod common;

use std::collections::BTreeSet;
use std::path::{Path, PathBuf};
use std::process::Command;

use nullspace::record::rerun::run_color;

const RUNS: [&str; 2] = ["case2_ideal_msr", "case2_engine_msr"];

/// `scene compare` of the two Case II scenes for 0.3 s, with `extra` flags; the recording.
fn compare(name: &str, extra: &[&str]) -> PathBuf {
    let cases = [
        "scenes/case2_ideal_msr.toml",
        "scenes/case2_engine_msr.toml",
    ];
    let args: Vec<&str> = ["compare", cases[0], cases[1], "--duration", "0.3"]
        .into_iter()
        .chain(extra.iter().copied())
        .collect();
    scene(name, &args)
}

/// `scene ARGS --save <scratch>/name`; the recording.
fn scene(name: &str, args: &[&str]) -> PathBuf {
    let rrd = common::scratch("compare_view").join(name);
    let _ = std::fs::remove_file(&rrd);
    let out = Command::new(env!("CARGO_BIN_EXE_scene"))
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .args(args)
        .args(["--save", rrd.to_str().unwrap()])
        .output()
        .expect("scene runs");
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    rrd
}

/// Rerun's packed colour `0xRRGGBBAA`.
fn packed([r, g, b, a]: [u8; 4]) -> u32 {
    u32::from_be_bytes([r, g, b, a])
}

fn views_of(file: &Path) -> Vec<(String, Vec<String>)> {
    common::rrd::blueprint_views(file)
}

fn view<'a>(views: &'a [(String, Vec<String>)], name: &str) -> &'a [String] {
    &views
        .iter()
        .find(|(n, _)| n == name)
        .unwrap_or_else(|| panic!("no view {name:?} in {:?}", names(views)))
        .1
}

fn names(views: &[(String, Vec<String>)]) -> Vec<&str> {
    views.iter().map(|(n, _)| n.as_str()).collect()
}

#[test]
fn the_layout_comes_before_the_data_and_turns_off_automatic_views() {
    let file = compare("order.rrd", &[]);
    let chunks = common::rrd::chunks(&file);
    let first_blueprint = chunks.iter().position(|(bp, _)| *bp).expect("a blueprint");
    let first_data = chunks
        .iter()
        .position(|(bp, c)| !bp && !c.is_static())
        .expect("time series");
    assert!(
        first_blueprint < first_data,
        "the blueprint (chunk {first_blueprint}) must come before the runs' data (chunk \
         {first_data}), or a viewer loading the file starts on its automatic layout"
    );
    let viewport = chunks
        .iter()
        .filter(|(bp, c)| *bp && c.entity_path().to_string() == "/viewport")
        .count();
    assert!(viewport > 0, "the blueprint has a viewport");
    let s = common::read_rrd(&file);
    assert_eq!(s["blueprints"].as_u64(), Some(1), "one blueprint store");
}

#[test]
fn every_view_overlays_one_quantity_of_every_run_and_names_existing_entities() {
    let file = compare("views.rrd", &[]);
    let views = views_of(&file);
    let expect_both = |name: &str, rel: &str| {
        let q = view(&views, name);
        for r in RUNS {
            let want = format!("/{r}/{rel}");
            assert!(
                q.iter()
                    .any(|x| x.trim_start_matches("+ ").starts_with(&want)),
                "view {name:?} misses {want}: {q:?}"
            );
        }
    };
    expect_both("3-D", "world");
    expect_both("events", "events");
    // A view of one series of a group shows the group's entity of every run, and only that
    // series of it (`SeriesLines:visible_series` overrides).
    let picks = common::rrd::blueprint_series_picks(&file);
    let expect_series = |name: &str, group: &str, i: usize, count: usize| {
        expect_both(name, group);
        for r in RUNS {
            let entity = format!("/{r}/{group}");
            let mask: Vec<bool> = (0..count).map(|j| j == i).collect();
            let got: Vec<&Vec<bool>> = picks
                .iter()
                .filter(|(v, e, _)| v == name && *e == entity)
                .map(|(_, _, m)| m)
                .collect();
            assert_eq!(got, [&mask], "view {name:?} shows series {i} of {entity}");
        }
    };
    // The derived errors are the first two series of the tool's entity.
    expect_series("tool position error (m)", "plots/ee", 0, 12);
    expect_series("orientation error (rad)", "plots/ee", 1, 12);
    for k in 1..=2 {
        expect_series(&format!("task {k} error"), "plots/task_err", k - 1, 2);
    }
    for i in 1..=7 {
        expect_series(&format!("tau {i}"), "plots/tau", i - 1, 7);
        expect_series(&format!("tau_ext {i}"), "plots/tau_ext", i - 1, 7);
        expect_series(&format!("q {i}"), "plots/q", i - 1, 7);
    }
    for (i, a) in ["x", "y", "z"].iter().enumerate() {
        expect_series(
            &format!("contact force {a} (N)"),
            "plots/contact_force",
            i,
            3,
        );
    }
    expect_both("contact active", "plots/contact_active");
    assert_eq!(view(&views, "comparison"), ["+ /comparison"]);

    // Every query names an entity (or a subtree) the recording holds (events aside: these
    // 0.3-s runs have none).
    let s = common::read_rrd(&file);
    let entities: BTreeSet<&str> = s["entities"]
        .as_object()
        .expect("entities")
        .keys()
        .map(String::as_str)
        .collect();
    for (name, queries) in views.iter().filter(|(n, _)| n != "events") {
        for q in queries {
            let path = q.trim_start_matches("+ ").trim_end_matches("/**");
            assert!(
                entities
                    .iter()
                    .any(|e| *e == path || e.starts_with(&format!("{path}/"))),
                "view {name:?} queries {q}, which the recording does not hold"
            );
        }
    }
    // The comparison table, and events that name their run.
    assert!(s["entities"]["/comparison"]["static_rows"].as_u64() > Some(0));
    let text = common::rrd::chunks(&file)
        .into_iter()
        .filter(|(bp, c)| !bp && c.entity_path().to_string() == "/comparison")
        .flat_map(|(_, c)| common::rrd::chunk_strings(&c, "TextDocument:text"))
        .collect::<String>();
    for r in RUNS {
        assert!(text.contains(r), "the comparison table names {r}");
    }
}

#[test]
fn each_run_has_one_colour_in_every_view() {
    for (file, extra) in [
        ("colours.rrd", &[][..]),
        ("overlay.rrd", &["--layout", "overlay"][..]),
    ] {
        let file = compare(file, extra);
        let chunks = common::rrd::chunks(&file);
        let s = common::read_rrd(&file);
        for (i, r) in RUNS.iter().enumerate() {
            let c = packed(run_color(i));
            let colour = |rel: &str, component: &str| {
                let path = format!("/{r}/{rel}");
                let got = common::rrd::static_u32(&chunks, &path, component)
                    .unwrap_or_else(|| panic!("{path} has no {component}"));
                assert_eq!(got, [c], "{path} {component}: {got:x?}, run colour {c:x}");
            };
            let series_colour = |rel: &str, count: usize| {
                let path = format!("/{r}/{rel}");
                let got = common::rrd::static_u32(&chunks, &path, "SeriesLines:colors")
                    .unwrap_or_else(|| panic!("{path} has no SeriesLines:colors"));
                assert_eq!(
                    got,
                    vec![c; count],
                    "{path}: every series in the run's colour"
                );
            };
            for (rel, count) in [
                ("plots/ee", 12),
                ("plots/task_err", 2),
                ("plots/tau", 7),
                ("plots/tau_ext", 7),
                ("plots/contact_force", 3),
            ] {
                series_colour(rel, count);
            }
            colour("world/label", "Points3D:colors");
            colour("world/tool/actual", "Points3D:colors");
            colour("world/tool_path/actual", "LineStrips3D:colors");
            // The robot's links: every visual of the URDF in the run's colour.
            let visuals: Vec<String> = s["entities"]
                .as_object()
                .expect("entities")
                .keys()
                .filter(|k| k.starts_with(&format!("/{r}/world/robot/")))
                .filter(|k| k.contains("/visual_geometries/") && k.contains("/visual_"))
                .cloned()
                .collect();
            assert_eq!(visuals.len(), 9, "{r}: the LWR's 9 visuals");
            for v in &visuals {
                let tinted = ["Capsules3D", "Cylinders3D", "Ellipsoids3D", "Boxes3D"]
                    .iter()
                    .filter_map(|a| common::rrd::static_u32(&chunks, v, &format!("{a}:colors")))
                    .next();
                assert_eq!(tinted, Some(vec![c]), "{v} in the run's colour");
            }
        }
    }
}

/// The single-run layout's two tool tabs each show their part of the tool's entity
/// `plots/ee`: the positions (`ee_x..zd`), and the orientation error with its angle
/// (`ori_eta`, `ori_eps1..3`, `ori_angle`); the tool error tab its series `tool_err`.
#[test]
fn the_single_run_layout_shows_each_part_of_the_tool_entity() {
    let args = ["run", "scenes/case2_engine_msr.toml", "--duration", "0.1"];
    let rrd = scene("single.rrd", &args);
    let picks = common::rrd::blueprint_series_picks(&rrd);
    let mask = |shown: &[usize]| -> Vec<bool> { (0..12).map(|i| shown.contains(&i)).collect() };
    for (view, shown) in [
        ("tool (m)", &[2, 3, 4, 5, 6, 7][..]),
        ("orientation error", &[1, 8, 9, 10, 11][..]),
        ("tool position error (m)", &[0][..]),
    ] {
        let got: Vec<&Vec<bool>> = picks
            .iter()
            .filter(|(v, e, _)| v == view && e == "/plots/ee")
            .map(|(_, _, m)| m)
            .collect();
        assert_eq!(got, [&mask(shown)], "view {view:?}");
    }
    let names = common::rrd::series_names(&common::rrd::chunks(&rrd), "/plots/ee");
    assert_eq!(names[8..], ["ori_eta", "ori_eps1", "ori_eps2", "ori_eps3"]);
    assert_eq!(names[..2], ["tool_err", "ori_angle"]);
}
