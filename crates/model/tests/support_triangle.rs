//! The support triangle and its inequality rows (docs/math.md §3).

use omnimpc_model::{RobotModel, SupportTriangle};
use proptest::prelude::*;

/// Independent point-in-triangle test by barycentric coordinates.
fn barycentric_inside(p: [f64; 2], t: [[f64; 2]; 3]) -> bool {
    let [a, b, c] = t;
    let det = (b[1] - c[1]) * (a[0] - c[0]) + (c[0] - b[0]) * (a[1] - c[1]);
    let l1 = ((b[1] - c[1]) * (p[0] - c[0]) + (c[0] - b[0]) * (p[1] - c[1])) / det;
    let l2 = ((c[1] - a[1]) * (p[0] - c[0]) + (a[0] - c[0]) * (p[1] - c[1])) / det;
    let l3 = 1.0 - l1 - l2;
    l1 >= 0.0 && l2 >= 0.0 && l3 >= 0.0
}

#[test]
fn pepper_triangle_edges_and_normals() {
    let model = RobotModel::pepper().expect("built-in model");
    let triangle = model.support_triangle();
    // The front edge (FR-FL) has the outward normal +x and lifts the back wheel.
    let front = triangle.edge_lifting(2).expect("front edge");
    assert!((front.normal[0] - 1.0).abs() < 1e-12 && front.normal[1].abs() < 1e-12);
    assert!((front.length_m - 0.310).abs() < 1e-3);
    for lifted in [0, 1] {
        let e = triangle.edge_lifting(lifted).expect("rear edge");
        assert!((e.length_m - 0.3027).abs() < 1e-3);
        assert!(e.normal[0] < 0.0);
    }
    // docs/pepper.md: the CoM is 0.0805 m from the front edge and 0.0919 m from the rear edges.
    let base = model.base_mass_position_m();
    let com = [model.com_m[0] - base[0], model.com_m[1] - base[1]];
    assert!((-front.signed_distance(com) - 0.0805).abs() < 5e-4);
    assert!((-triangle.edge_lifting(0).expect("edge").signed_distance(com) - 0.0919).abs() < 5e-4);
}

#[test]
fn margins_shrink_the_triangle_and_impossible_margins_are_rejected() {
    let contacts = [[0.09, 0.155], [0.09, -0.155], [-0.17, 0.0]];
    let t = SupportTriangle::new(contacts, [0.0; 3]).expect("triangle");
    let (_, r) = t.incircle();
    assert!(r > 0.08 && r < 0.1, "inradius {r}");
    let shrunk = t.with_margins([0.0, 0.0, 0.03]).expect("shrunk");
    // A point 2 cm behind the front edge: inside the plain triangle, outside the shrunk one.
    assert!(t.contains([0.07, 0.0], 0.0) && !shrunk.contains([0.07, 0.0], 0.0));
    assert!(SupportTriangle::new(contacts, [0.0, 0.0, r + 0.001]).is_err());
    assert!(SupportTriangle::new([[0.0, 0.0], [1.0, 1.0], [2.0, 2.0]], [0.0; 3]).is_err());
}

proptest! {
    #[test]
    fn rows_agree_with_a_point_in_triangle_test(
        x in -0.3..0.2f64, y in -0.2..0.2f64,
        ax in -0.5..0.5f64, ay in -0.5..0.5f64, bx in -0.5..0.5f64, by in -0.5..0.5f64,
        cx in -0.5..0.5f64, cy in -0.5..0.5f64,
    ) {
        let contacts = [[ax, ay], [bx, by], [cx, cy]];
        if let Ok(t) = SupportTriangle::new(contacts, [0.0; 3]) {
            let p = [x, y];
            // Skip points within 1e-9 m of an edge, where both tests are a coin toss.
            let near_edge = t.edges().iter().any(|e| e.signed_distance(p).abs() < 1e-9);
            if !near_edge {
                prop_assert_eq!(t.contains(p, 0.0), barycentric_inside(p, contacts));
            }
        }
    }
}
