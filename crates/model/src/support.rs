//! The support triangle of the three wheel contacts and its inequality rows
//! (docs/math.md §3).

use crate::error::ModelError;

/// One edge of the support triangle.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TriangleEdge {
    /// Start vertex (counter-clockwise order), m.
    pub start_m: [f64; 2],
    /// End vertex, m.
    pub end_m: [f64; 2],
    /// Wheel indices (driver order) at the start and end vertices: the wheels
    /// that stay on the ground when the robot tilts about this edge.
    pub wheels: [usize; 2],
    /// The wheel that lifts off when the robot tilts about this edge.
    pub lifted_wheel: usize,
    /// Outward unit normal.
    pub normal: [f64; 2],
    /// Edge length, m.
    pub length_m: f64,
    /// Margin by which the allowed region is shrunk on this side, m.
    pub margin_m: f64,
}

impl TriangleEdge {
    /// Signed distance of `point` from the edge line along the outward normal
    /// (negative inside), m.
    pub fn signed_distance(&self, point: [f64; 2]) -> f64 {
        self.normal[0] * (point[0] - self.start_m[0])
            + self.normal[1] * (point[1] - self.start_m[1])
    }

    /// The row `a . x <= bound` of the shrunk triangle for this edge:
    /// `normal . x <= normal . start - margin`.
    pub fn inside_row(&self) -> ([f64; 2], f64) {
        (
            self.normal,
            self.normal[0] * self.start_m[0] + self.normal[1] * self.start_m[1] - self.margin_m,
        )
    }
}

/// The triangle of the three wheel contacts, with a safety margin per edge.
///
/// Coordinates are in whatever planar frame the contacts were given in; the
/// robot model gives them in the base's yaw frame with the origin at the base
/// mass (see [`crate::RobotModel::support_triangle`]).
#[derive(Clone, Debug, PartialEq)]
pub struct SupportTriangle {
    edges: [TriangleEdge; 3],
    contacts_m: [[f64; 2]; 3],
}

impl SupportTriangle {
    /// Build from the wheel contacts (driver order) and the margins of the edges
    /// opposite each wheel (`margins_m[i]` shrinks the edge that wheel `i` lifts off).
    pub fn new(contacts_m: [[f64; 2]; 3], margins_m: [f64; 3]) -> Result<Self, ModelError> {
        let [a, b, c] = contacts_m;
        let cross = (b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0]);
        if !cross.is_finite() || cross.abs() < 1e-9 {
            return Err(ModelError::DegenerateSupport(format!(
                "wheel contacts {contacts_m:?} are collinear or not finite"
            )));
        }
        // Counter-clockwise vertex order as wheel indices.
        let order = if cross > 0.0 { [0, 1, 2] } else { [0, 2, 1] };
        let mut edges = [TriangleEdge {
            start_m: [0.0; 2],
            end_m: [0.0; 2],
            wheels: [0, 0],
            lifted_wheel: 0,
            normal: [0.0; 2],
            length_m: 0.0,
            margin_m: 0.0,
        }; 3];
        for k in 0..3 {
            let i = order[k];
            let j = order[(k + 1) % 3];
            let lifted = order[(k + 2) % 3];
            let (p, q) = (contacts_m[i], contacts_m[j]);
            let d = [q[0] - p[0], q[1] - p[1]];
            let length = (d[0] * d[0] + d[1] * d[1]).sqrt();
            let margin = margins_m[lifted];
            if !margin.is_finite() || margin < 0.0 {
                return Err(ModelError::DegenerateSupport(format!(
                    "margin {margin} m of the edge opposite wheel {lifted} is negative or not finite"
                )));
            }
            edges[k] = TriangleEdge {
                start_m: p,
                end_m: q,
                wheels: [i, j],
                lifted_wheel: lifted,
                // rot(-90 deg) (dx, dy) = (dy, -dx)
                normal: [d[1] / length, -d[0] / length],
                length_m: length,
                margin_m: margin,
            };
        }
        let triangle = Self { edges, contacts_m };
        let (centre, radius) = triangle.incircle();
        if margins_m.iter().any(|&m| m >= radius) {
            return Err(ModelError::DegenerateSupport(format!(
                "margins {margins_m:?} m leave no room: the inscribed circle's radius is {radius:.4} m (centre {centre:?})"
            )));
        }
        Ok(triangle)
    }

    /// The three edges, counter-clockwise.
    pub fn edges(&self) -> &[TriangleEdge; 3] {
        &self.edges
    }

    /// The edge about which the robot tilts when wheel `lifted_wheel` lifts off.
    pub fn edge_lifting(&self, lifted_wheel: usize) -> Option<&TriangleEdge> {
        self.edges.iter().find(|e| e.lifted_wheel == lifted_wheel)
    }

    /// The wheel contacts in driver order.
    pub fn contacts_m(&self) -> [[f64; 2]; 3] {
        self.contacts_m
    }

    /// Centre and radius of the inscribed circle (m): the point farthest from every edge.
    pub fn incircle(&self) -> ([f64; 2], f64) {
        let mut centre = [0.0; 2];
        let mut perimeter = 0.0;
        for e in &self.edges {
            // The incentre weights each vertex by the length of the opposite edge.
            let opposite = self.contacts_m[e.lifted_wheel];
            centre[0] += e.length_m * opposite[0];
            centre[1] += e.length_m * opposite[1];
            perimeter += e.length_m;
        }
        centre = [centre[0] / perimeter, centre[1] / perimeter];
        let radius = -self.edges[0].signed_distance(centre);
        (centre, radius)
    }

    /// Whether `point` satisfies the three shrunk-triangle rows (with `tolerance_m` slack).
    pub fn contains(&self, point: [f64; 2], tolerance_m: f64) -> bool {
        self.edges.iter().all(|e| {
            let (a, bound) = e.inside_row();
            a[0] * point[0] + a[1] * point[1] <= bound + tolerance_m
        })
    }

    /// The smallest distance from `point` to the edge lines, counted positive
    /// inside the (unshrunk) triangle (m): the CoP margin actually left.
    pub fn margin_of(&self, point: [f64; 2]) -> f64 {
        self.edges
            .iter()
            .map(|e| -e.signed_distance(point))
            .fold(f64::INFINITY, f64::min)
    }

    /// The same triangle with other margins.
    pub fn with_margins(&self, margins_m: [f64; 3]) -> Result<Self, ModelError> {
        Self::new(self.contacts_m, margins_m)
    }
}
