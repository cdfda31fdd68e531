//! `plan --robustness N [--seed S]`: each target's decisions over perturbed copies of its box
//! (the model of `pushdrag::perception::robustness`), as the `robustness` key of its JSON.

use pushdrag::model::{BlockName, Layer};
use pushdrag::perception::robustness::{ErrorModel, Robustness};
use pushdrag::planner::Stage;

/// The `robustness` object of one target's JSON (worked out by `plan_frame` on the points
/// its blocks count: the points the filter kept).
pub fn robustness_json(found: &Robustness) -> serde_json::Value {
    let model = ErrorModel::default();
    let mut stages = serde_json::Map::new();
    for (stage, shares) in Stage::ALL.iter().zip(&found.stages) {
        let options: serde_json::Map<String, serde_json::Value> = shares
            .iter()
            .map(|(strategy, share)| (strategy.as_str().to_owned(), serde_json::json!(share)))
            .collect();
        stages.insert(
            stage.as_str().to_owned(),
            serde_json::Value::Object(options),
        );
    }
    let mut flips = serde_json::Map::new();
    for (layer, counts) in Layer::ALL.iter().zip(&found.points_to_flip) {
        let blocks: serde_json::Map<String, serde_json::Value> = BlockName::ALL
            .iter()
            .zip(counts)
            .map(|(name, count)| (name.to_string(), serde_json::json!(count)))
            .collect();
        flips.insert(
            format!("layer{}", layer.number()),
            serde_json::Value::Object(blocks),
        );
    }
    serde_json::json!({
        "samples": found.samples,
        "seed": found.seed,
        "model": {
            "centre_sigma_m": model.centre_sigma_m,
            "size_sigma": model.size_sigma,
            "depth_sigma_m": model.depth_sigma_m,
        },
        "stages": stages,
        "points_to_flip": flips,
    })
}
