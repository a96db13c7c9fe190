//! The Foxglove layout of the live view (and of recordings) for one fleet (`rpf layout`):
//! the 3D scene over the fleet's arena, the gains and batteries plotted for each of its
//! enabled drones by name, the log, the drones' table, and the 3D panel's click-to-goal
//! publishing to the first drone's goal topic. The panels read this crate's topics, so the
//! layout is made here, beside them. The shipped `layouts/rpf-live.json` is the layout of the
//! repository's `fleet.toml` (the binary's test keeps them equal).

use rpf_fleet::Fleet;
use serde_json::{Value, json};

/// The layout as the file holds it: pretty JSON ending in a newline.
pub fn layout_json(fleet: &Fleet) -> String {
    let mut text = serde_json::to_string_pretty(&layout(fleet)).unwrap_or_default();
    text.push('\n');
    text
}

/// One line per enabled drone of `field` in `/station/drones`, labelled by drone.
fn per_drone(fleet: &Fleet, field: &str) -> Value {
    let paths: Vec<Value> = fleet
        .enabled()
        .map(|d| {
            json!({
                "value": format!("{}.drones[:]{{name=={:?}}}.{field}", crate::DRONES_TOPIC, d.name),
                "enabled": true,
                "timestampMethod": "receiveTime",
                "label": format!("{} {field}", d.name),
            })
        })
        .collect();
    Value::Array(paths)
}

fn plot(fleet: &Fleet, title: &str, field: &str) -> Value {
    json!({
        "title": title,
        "paths": per_drone(fleet, field),
        "showXAxisLabels": true,
        "showYAxisLabels": true,
        "showLegend": true,
        "legendDisplay": "floating",
        "showPlotValuesInLegend": true,
        "isSynced": true,
        "xAxisVal": "timestamp",
        "followingViewWidth": 30,
        "sidebarDimension": 240
    })
}

/// The 3D panel: the camera on the arena's centre, far enough back to see all of it, a
/// half-metre grid over it, and click-to-goal for the first enabled drone.
fn scene(fleet: &Fleet) -> Value {
    let (min, max) = (fleet.arena.min, fleet.arena.max);
    let center = [(min.x + max.x) / 2.0, (min.y + max.y) / 2.0, 0.0];
    // Whole metres, so that half-metre divisions land on the grid's lines.
    let size = (max.x - min.x).max(max.y - min.y).ceil().max(1.0);
    let goal = fleet.enabled().next().map_or_else(
        || crate::control::GOAL_TOPIC.to_owned(),
        |d| format!("{}/{}", crate::control::GOAL_TOPIC, d.name),
    );
    json!({
        "cameraState": {
            "perspective": true,
            "distance": (size * 1.75).ceil(),
            "phi": 50,
            "thetaOffset": 45,
            "targetOffset": [0, 0, 0],
            "target": center,
            "targetOrientation": [0, 0, 0, 1],
            "fovy": 45,
            "near": 0.01,
            "far": 500
        },
        "followMode": "follow-none",
        "followTf": "world",
        "scene": { "enableStats": false, "transforms": { "showLabel": true, "axisScale": 0.5 } },
        "transforms": { "frame:world": { "visible": true } },
        "topics": {
            crate::SCENE_TOPIC: { "visible": true },
            crate::TRANSFORMS_TOPIC: { "visible": true }
        },
        "layers": {
            "rpf-grid": {
                "visible": true,
                "frameLocked": true,
                "label": "Grid",
                "instanceId": "rpf-grid",
                "layerId": "foxglove.Grid",
                "frameId": "world",
                "size": size,
                "divisions": (size * 2.0) as u32,
                "lineWidth": 1,
                "color": "#248eff40",
                "position": center,
                "rotation": [0, 0, 0],
                "order": 1
            }
        },
        "publish": {
            "type": "point",
            "pointTopic": goal,
            "poseTopic": goal,
            "poseEstimateTopic": "/initialpose",
            "poseEstimateXDeviation": 0.5,
            "poseEstimateYDeviation": 0.5,
            "poseEstimateThetaDeviation": 0.26179939
        }
    })
}

/// The whole layout, as Foxglove's **Layout → Import from file** reads it.
pub fn layout(fleet: &Fleet) -> Value {
    json!({
        "configById": {
            "3D!rpfscene": scene(fleet),
            "Plot!rpfeta": plot(fleet, "η (repulsive gain) per drone", "eta"),
            "Plot!rpflambda": plot(fleet, "λ (attractive gain) per drone", "lambda"),
            "Plot!rpfbattery": plot(fleet, "battery per drone, V", "battery_v"),
            "RosOut!rpflog": { "searchTerms": [], "minLogLevel": 1, "topicToRender": crate::LOG_TOPIC },
            "Table!rpfdrones": { "topicPath": format!("{}.drones", crate::DRONES_TOPIC) }
        },
        "globalVariables": {},
        "userNodes": {},
        "linkedGlobalVariables": [],
        "playbackConfig": { "speed": 1, "messageOrder": "receiveTime" },
        "layout": {
            "direction": "row",
            "first": {
                "direction": "column",
                "first": "3D!rpfscene",
                "second": "RosOut!rpflog",
                "splitPercentage": 70
            },
            "second": {
                "direction": "column",
                "first": {
                    "direction": "column",
                    "first": "Plot!rpfeta",
                    "second": {
                        "direction": "column",
                        "first": "Plot!rpflambda",
                        "second": "Plot!rpfbattery",
                        "splitPercentage": 50
                    },
                    "splitPercentage": 33
                },
                "second": "Table!rpfdrones",
                "splitPercentage": 70
            },
            "splitPercentage": 55
        }
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn another_fleet_plots_its_own_drones_and_steers_its_first() {
        let text = include_str!("../../fleet.toml")
            .replace("name = \"cf1\"", "name = \"alpha\"")
            .replace("min = [-2.0, -2.0]", "min = [-3.0, -2.0]");
        let fleet = Fleet::from_toml(&text, "lab.toml").unwrap();
        let l = layout(&fleet);
        let eta = l["configById"]["Plot!rpfeta"]["paths"].as_array().unwrap();
        assert_eq!(eta.len(), fleet.enabled().count());
        assert_eq!(eta[0]["value"], "/station/drones.drones[:]{name==\"alpha\"}.eta");
        assert_eq!(eta[0]["label"], "alpha eta");
        let scene = &l["configById"]["3D!rpfscene"];
        assert_eq!(scene["publish"]["pointTopic"], "/goal/alpha");
        assert_eq!(scene["layers"]["rpf-grid"]["size"], 5.0);
        assert_eq!(scene["cameraState"]["target"], json!([-0.5, 0.0, 0.0]));
        let all = layout_json(&fleet);
        assert!(!all.contains("cf1"), "the default fleet's first drone is gone");
    }
}
