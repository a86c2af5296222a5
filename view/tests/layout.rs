//! The Foxglove layout in deploy/foxglove/ shows what the view serves: the scene (its 3D panel
//! follows the walker's frame) and plots of fields that footfall's topics have.

use footfall_msgs::{Topic, TOPICS};
use footfall_view::scene::WALKER_FRAME;
use footfall_view::{scene_topic, tf_topic};
use serde_json::Value;

const LAYOUT: &str = include_str!("../../deploy/foxglove/footfall.json");

#[test]
fn the_layout_shows_the_scene_energy_and_plan_time_of_the_default_robot() {
    let layout: Value = serde_json::from_str(LAYOUT).unwrap();
    let panels = layout["configById"].as_object().unwrap();
    let three_d = panels
        .iter()
        .find(|(id, _)| id.starts_with("3D!"))
        .map(|(_, c)| c)
        .expect("a 3D panel");
    assert_eq!(three_d["followTf"], WALKER_FRAME);
    for t in [scene_topic("sim"), tf_topic("sim")] {
        assert_eq!(three_d["topics"][&t]["visible"], true, "{t}");
    }
    let mut plotted = Vec::new();
    for (id, c) in panels.iter().filter(|(id, _)| id.starts_with("Plot!")) {
        for p in c["paths"].as_array().unwrap() {
            // "<key>".<field>: a topic of robot `sim` and a field of its schema
            let v = p["value"].as_str().unwrap();
            let (key, field) = v[1..]
                .split_once("\".")
                .unwrap_or_else(|| panic!("{id}: {v}"));
            // an element of an array field: `energy[0]`
            let field = match field.split_once('[') {
                Some((name, index)) => {
                    assert!(
                        index
                            .strip_suffix(']')
                            .is_some_and(|i| i.parse::<usize>().is_ok()),
                        "{id}: {v}"
                    );
                    name
                }
                None => field,
            };
            let topic = Topic::from_key(key).unwrap_or_else(|| panic!("{id}: {key}"));
            assert_eq!(key, topic.key("sim"));
            let schema = TOPICS.iter().find(|t| t.0 == topic).unwrap().2;
            assert!(
                schema.lines().any(|l| l.ends_with(&format!(" {field}"))),
                "{id}: {field} is not a field of {key}"
            );
            plotted.push(field.to_owned());
        }
    }
    assert!(plotted.iter().any(|f| f == "energy_j"), "{plotted:?}");
    assert!(plotted.iter().any(|f| f == "solve_time_s"), "{plotted:?}");
    assert!(plotted.iter().any(|f| f == "capture_energy"), "{plotted:?}");
    // every panel is placed in the layout tree
    let tree = layout["layout"].to_string();
    for id in panels.keys() {
        assert!(tree.contains(id.as_str()), "{id} not in the layout");
    }
}
