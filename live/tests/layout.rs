//! The shipped Foxglove layout (`layouts/rpf-live.json`) is JSON the app can import, and
//! every topic it names is one the live view publishes or takes.

use std::collections::BTreeSet;

fn topics_in(value: &serde_json::Value, out: &mut BTreeSet<String>) {
    match value {
        serde_json::Value::String(s) => {
            // A topic, or a message path that starts with one (`/station/drones.drones[:]…`).
            if let Some(topic) =
                s.strip_prefix('/').map(|rest| rest.split(['.', '{', '[']).next().unwrap_or(rest))
            {
                out.insert(format!("/{topic}"));
            }
        }
        serde_json::Value::Array(items) => items.iter().for_each(|v| topics_in(v, out)),
        serde_json::Value::Object(map) => {
            for (key, v) in map {
                if key.starts_with('/') {
                    out.insert(key.clone());
                }
                topics_in(v, out);
            }
        }
        _ => {}
    }
}

#[test]
fn the_layout_names_only_the_live_views_topics() {
    let text =
        std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/../layouts/rpf-live.json")).unwrap();
    let layout: serde_json::Value = serde_json::from_str(&text).expect("the layout is JSON");
    assert!(
        layout["configById"].is_object() && layout["layout"].is_object(),
        "a Foxglove layout: {layout:#}"
    );
    let mut named = BTreeSet::new();
    topics_in(&layout, &mut named);
    let published =
        [rpf_live::SCENE_TOPIC, rpf_live::TRANSFORMS_TOPIC, rpf_live::DRONES_TOPIC, rpf_live::LOG_TOPIC];
    for topic in &published {
        assert!(named.contains(*topic), "the layout shows {topic}: {named:?}");
    }
    let taken = |t: &str| t == rpf_live::control::GOAL_TOPIC || t.starts_with("/goal/");
    let unknown: Vec<_> = named.iter().filter(|t| !published.contains(&t.as_str()) && !taken(t)).collect();
    // The 3D panel's pose-estimate topic is the app's default, unused by rpf.
    assert!(unknown.iter().all(|t| *t == "/initialpose"), "topics rpf does not serve: {unknown:?}");
}
