//! The camera models against hand-computed values, round trips and refusals.

use super::*;

fn d435_like(name: &str, d: &[f64]) -> CameraModel {
    let k = [615.0, 0.0, 424.0, 0.0, 615.0, 240.0, 0.0, 0.0, 1.0];
    CameraModel::from_camera_info(name, d, &k, 848, 480).expect("a usable model")
}

#[test]
fn a_pinhole_ray_is_the_plain_normalized_pixel() {
    let model = d435_like("plumb_bob", &[0.0; 5]);
    assert_eq!(model.distortion, Distortion::None);
    let ray = model.ray([100.0, 50.0]).expect("ray");
    assert!((ray[0] - (100.0 - 424.0) / 615.0).abs() < 1e-15);
    assert!((ray[1] - (50.0 - 240.0) / 615.0).abs() < 1e-15);
}

#[test]
fn plumb_bob_matches_opencv_for_a_hand_computed_point() {
    // OpenCV's projectPoints formula written out for one point.
    let model = d435_like("plumb_bob", &[0.1, -0.05, 0.001, -0.002, 0.01]);
    let (x, y) = (0.2_f64, -0.1_f64);
    let r2 = x * x + y * y;
    let radial = 1.0 + 0.1 * r2 - 0.05 * r2 * r2 + 0.01 * r2 * r2 * r2;
    let xd = x * radial + 2.0 * 0.001 * x * y - 0.002 * (r2 + 2.0 * x * x);
    let yd = y * radial + 0.001 * (r2 + 2.0 * y * y) + 2.0 * -0.002 * x * y;
    let pixel = model.project([x, y, 1.0]).expect("in front");
    assert!((pixel[0] - (615.0 * xd + 424.0)).abs() < 1e-9);
    assert!((pixel[1] - (615.0 * yd + 240.0)).abs() < 1e-9);
    let ray = model.ray(pixel).expect("ray");
    assert!(
        (ray[0] - x).abs() < 1e-9 && (ray[1] - y).abs() < 1e-9,
        "{ray:?}"
    );
}

#[test]
fn every_model_round_trips_over_the_whole_image() {
    for (name, d) in [
        ("plumb_bob", vec![-0.05, 0.06, 0.0005, -0.0007, -0.02]),
        ("Brown Conrady", vec![0.1, -0.2, 0.001, 0.001, 0.05]),
        (
            "rational_polynomial",
            vec![0.4, -0.1, 0.0005, -0.0003, 0.01, 0.7, -0.05, 0.02],
        ),
        ("equidistant", vec![-0.01, 0.02, -0.01, 0.002]),
        (
            "Inverse Brown Conrady",
            vec![-0.05, 0.06, 0.0005, -0.0007, -0.02],
        ),
    ] {
        let model = d435_like(name, &d);
        let table = RayTable::new(&model).unwrap_or_else(|e| panic!("{name}: {e}"));
        assert_eq!(table.len(), 848 * 480);
        for (u, v) in [(0, 0), (847, 479), (424, 240), (10, 470)] {
            let ray = table.ray(u, v).expect("inside");
            let back = model
                .project([f64::from(ray[0]), f64::from(ray[1]), 1.0])
                .expect("in front");
            assert!(
                (back[0] - f64::from(u)).abs() < 0.01 && (back[1] - f64::from(v)).abs() < 0.01,
                "{name} at ({u}, {v}): {back:?}"
            );
        }
    }
}

#[test]
fn inverse_brown_conrady_applies_the_formula_from_pixel_to_ray() {
    let d = [-0.05, 0.06, 0.0005, -0.0007, -0.02];
    let inverse = d435_like("Inverse Brown Conrady", &d);
    let forward = d435_like("plumb_bob", &d);
    // The inverse model's ray of a pixel is the forward model's distortion of the
    // normalized pixel.
    let pixel = [700.0, 400.0];
    let normalized = [(700.0 - 424.0) / 615.0, (400.0 - 240.0) / 615.0];
    let ray = inverse.ray(pixel).expect("ray");
    let expected = forward
        .project([normalized[0], normalized[1], 1.0])
        .expect("pixel");
    assert!((ray[0] - (expected[0] - 424.0) / 615.0).abs() < 1e-12);
    assert!((ray[1] - (expected[1] - 240.0) / 615.0).abs() < 1e-12);
}

#[test]
fn a_model_that_folds_over_is_refused_naming_the_worst_pixel() {
    // A strong negative k1 folds the image's corners back: no ray reaches them.
    let model = d435_like("plumb_bob", &[-2.5, 0.0, 0.0, 0.0, 0.0]);
    match RayTable::new(&model) {
        Err(CameraModelError::NotInvertible { name, u, v, .. }) => {
            assert_eq!(name, "plumb_bob");
            assert!(
                u == 0 || u == 847 || v == 0 || v == 479,
                "a corner: ({u}, {v})"
            );
        }
        other => panic!("expected NotInvertible, got {other:?}"),
    }
}

#[test]
fn unknown_models_bad_counts_and_bad_intrinsics_are_refused() {
    let k = [615.0, 0.0, 424.0, 0.0, 615.0, 240.0, 0.0, 0.0, 1.0];
    let error = CameraModel::from_camera_info("mei", &[0.1], &k, 848, 480).expect_err("no");
    assert!(
        error.to_string().contains("unknown distortion model `mei`"),
        "{error}"
    );
    let error =
        CameraModel::from_camera_info("plumb_bob", &[0.1, 0.2], &k, 848, 480).expect_err("no");
    assert!(error.to_string().contains("takes 4 or 5"), "{error}");
    let error =
        CameraModel::from_camera_info("plumb_bob", &[f64::NAN; 5], &k, 848, 480).expect_err("no");
    assert!(error.to_string().contains("not all finite"), "{error}");
    let mut bad = k;
    bad[0] = 0.0;
    assert!(CameraModel::from_camera_info("plumb_bob", &[], &bad, 848, 480).is_err());
    assert!(CameraModel::from_camera_info("plumb_bob", &[], &k, 100_000, 100_000).is_err());
}

#[test]
fn seeded_projection_of_inverse_brown_conrady_is_the_iterations_answer() {
    let model = d435_like(
        "Inverse Brown Conrady",
        &[-0.055, 0.065, -0.0009, 0.0004, -0.021],
    );
    let seeds = ProjectionSeeds::new(&model).expect("seeds for this model");
    assert!(!seeds.is_empty() && seeds.len() < MOST_PIXELS as usize);
    assert!(ProjectionSeeds::new(&d435_like("plumb_bob", &[0.1, 0.0, 0.0, 0.0, 0.0])).is_none());
    let (mut points, mut outside) = (0, 0);
    // Rays across twice the image's view: about +-0.69 across, +-0.39 down.
    for row in 0..=300 {
        for column in 0..=400 {
            let ray = [
                -1.4 + 2.8 * f64::from(column) / 400.0,
                -0.8 + 1.6 * f64::from(row) / 300.0,
            ];
            let exact = model.distort(ray).expect("an answer");
            // Far outside the view the iteration may stop short of a solution: no truth there.
            let back = brown_conrady(&[-0.055, 0.065, -0.021], &[-0.0009, 0.0004], exact);
            if (back[0] - ray[0]).hypot(back[1] - ray[1]) > 1e-9 {
                continue;
            }
            let pixel = [615.0 * exact[0] + 424.0, 615.0 * exact[1] + 240.0];
            let in_image =
                pixel[0] >= -0.5 && pixel[0] < 847.5 && pixel[1] >= -0.5 && pixel[1] < 479.5;
            match seeds.distorted(ray) {
                Seeded::Point(point) => {
                    points += 1;
                    assert!(
                        (point[0] - exact[0]).abs() < 1e-9 && (point[1] - exact[1]).abs() < 1e-9,
                        "{ray:?}: {point:?} against {exact:?}"
                    );
                }
                Seeded::Outside => {
                    outside += 1;
                    assert!(!in_image, "{ray:?} lands on {pixel:?}, inside the image");
                }
                Seeded::Unknown => assert!(!in_image, "{ray:?}: no answer inside the image"),
            }
        }
    }
    assert!(
        points > 20_000 && outside > 20_000,
        "{points} points, {outside} outside"
    );
    assert_eq!(seeds.distorted([f64::NAN, 0.0]), Seeded::Unknown);
}
