//! Closed triangle-mesh primitives (boxes, frustums/cylinders, spheres, tori) and helpers to
//! place them. All are watertight with outward-facing triangles.

use nalgebra::{Isometry3, Point3, Translation3, UnitQuaternion, Vector3};

use crate::mesh::TriMesh;

/// An axis-aligned box centred at the origin with half extents `h`.
pub fn cuboid(h: [f64; 3]) -> TriMesh {
    let mut vertices = Vec::with_capacity(8);
    for i in 0..8 {
        let s = |b: usize| if i & (1 << b) != 0 { 1.0 } else { -1.0 };
        vertices.push([
            (s(0) * h[0]) as f32,
            (s(1) * h[1]) as f32,
            (s(2) * h[2]) as f32,
        ]);
    }
    // Corner index = x | y<<1 | z<<2; two outward triangles per face.
    let quads = [
        [0, 4, 6, 2],
        [1, 3, 7, 5],
        [0, 1, 5, 4],
        [2, 6, 7, 3],
        [0, 2, 3, 1],
        [4, 5, 7, 6],
    ];
    let faces = quads
        .iter()
        .flat_map(|q| [[q[0], q[1], q[2]], [q[0], q[2], q[3]]])
        .collect();
    TriMesh { vertices, faces }
}

/// A frustum along y, centred at the origin, from `y = -height/2` (radius `r_bottom`) to
/// `y = height/2` (radius `r_top`), with caps. Equal radii give a cylinder, a zero radius a cone.
pub fn frustum(r_bottom: f64, r_top: f64, height: f64, segments: usize) -> TriMesh {
    let seg = segments.max(3);
    let mut vertices = Vec::with_capacity(2 * seg + 2);
    let h = height / 2.0;
    for (r, y) in [(r_bottom, -h), (r_top, h)] {
        for k in 0..seg {
            let a = std::f64::consts::TAU * k as f64 / seg as f64;
            vertices.push([(r * a.cos()) as f32, y as f32, (r * a.sin()) as f32]);
        }
    }
    let (cb, ct) = (2 * seg as u32, 2 * seg as u32 + 1);
    vertices.push([0.0, -h as f32, 0.0]);
    vertices.push([0.0, h as f32, 0.0]);
    let mut faces = Vec::with_capacity(4 * seg);
    for k in 0..seg as u32 {
        let n = (k + 1) % seg as u32;
        let (b0, b1, t0, t1) = (k, n, k + seg as u32, n + seg as u32);
        faces.push([b0, t0, t1]);
        faces.push([b0, t1, b1]);
        faces.push([cb, b0, b1]);
        faces.push([ct, t1, t0]);
    }
    TriMesh { vertices, faces }
}

/// A cylinder along y.
pub fn cylinder(r: f64, height: f64, segments: usize) -> TriMesh {
    frustum(r, r, height, segments)
}

/// A UV sphere.
pub fn sphere(r: f64, segments: usize) -> TriMesh {
    let (seg, rings) = (segments.max(4), (segments / 2).max(3));
    let mut vertices = vec![[0.0, r as f32, 0.0]];
    for i in 1..rings {
        let phi = std::f64::consts::PI * i as f64 / rings as f64;
        for k in 0..seg {
            let a = std::f64::consts::TAU * k as f64 / seg as f64;
            vertices.push([
                (r * phi.sin() * a.cos()) as f32,
                (r * phi.cos()) as f32,
                (r * phi.sin() * a.sin()) as f32,
            ]);
        }
    }
    vertices.push([0.0, -r as f32, 0.0]);
    let bottom = vertices.len() as u32 - 1;
    let ring = |i: u32, k: u32| 1 + i * seg as u32 + k % seg as u32;
    let mut faces = Vec::new();
    for k in 0..seg as u32 {
        faces.push([0, ring(0, k + 1), ring(0, k)]);
        faces.push([
            bottom,
            ring(rings as u32 - 2, k),
            ring(rings as u32 - 2, k + 1),
        ]);
    }
    for i in 0..rings as u32 - 2 {
        for k in 0..seg as u32 {
            faces.push([ring(i, k), ring(i, k + 1), ring(i + 1, k + 1)]);
            faces.push([ring(i, k), ring(i + 1, k + 1), ring(i + 1, k)]);
        }
    }
    TriMesh { vertices, faces }
}

/// A torus in the xz-plane around the y axis.
pub fn torus(major: f64, minor: f64, seg_major: usize, seg_minor: usize) -> TriMesh {
    let (a_n, b_n) = (seg_major.max(3), seg_minor.max(3));
    let mut vertices = Vec::with_capacity(a_n * b_n);
    for i in 0..a_n {
        let a = std::f64::consts::TAU * i as f64 / a_n as f64;
        for j in 0..b_n {
            let b = std::f64::consts::TAU * j as f64 / b_n as f64;
            let r = major + minor * b.cos();
            vertices.push([
                (r * a.cos()) as f32,
                (minor * b.sin()) as f32,
                (r * a.sin()) as f32,
            ]);
        }
    }
    let idx = |i: usize, j: usize| ((i % a_n) * b_n + j % b_n) as u32;
    let mut faces = Vec::with_capacity(2 * a_n * b_n);
    for i in 0..a_n {
        for j in 0..b_n {
            faces.push([idx(i, j), idx(i, j + 1), idx(i + 1, j + 1)]);
            faces.push([idx(i, j), idx(i + 1, j + 1), idx(i + 1, j)]);
        }
    }
    TriMesh { vertices, faces }
}

/// Applies a rigid transform to a mesh.
pub fn transform(mesh: &TriMesh, iso: &Isometry3<f64>) -> TriMesh {
    mesh.map_vertices(|p| {
        let q = iso * Point3::new(p[0] as f64, p[1] as f64, p[2] as f64);
        [q.x as f32, q.y as f32, q.z as f32]
    })
}

/// Moves a mesh by `t`.
pub fn at(mesh: TriMesh, t: [f64; 3]) -> TriMesh {
    transform(
        &mesh,
        &Isometry3::from_parts(
            Translation3::new(t[0], t[1], t[2]),
            UnitQuaternion::identity(),
        ),
    )
}

/// The rotation taking +y to `dir`.
pub fn y_to(dir: Vector3<f64>) -> UnitQuaternion<f64> {
    UnitQuaternion::rotation_between(&Vector3::y(), &dir).unwrap_or_else(|| {
        UnitQuaternion::from_axis_angle(&Vector3::x_axis(), std::f64::consts::PI)
    })
}

/// A round rod of radius `r` from `a` to `b`.
pub fn rod(a: [f64; 3], b: [f64; 3], r: f64, segments: usize) -> TriMesh {
    let (a, b) = (Vector3::from(a), Vector3::from(b));
    let d = b - a;
    let mid = (a + b) / 2.0;
    transform(
        &cylinder(r, d.norm(), segments),
        &Isometry3::from_parts(Translation3::from(mid), y_to(d)),
    )
}

/// A square bar of half-width `h` from `a` to `b`.
pub fn bar(a: [f64; 3], b: [f64; 3], h: f64) -> TriMesh {
    let (a, b) = (Vector3::from(a), Vector3::from(b));
    let d = b - a;
    let mid = (a + b) / 2.0;
    transform(
        &cuboid([h, d.norm() / 2.0, h]),
        &Isometry3::from_parts(Translation3::from(mid), y_to(d)),
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::collections::HashMap;

    /// Every edge of a closed, consistently oriented mesh appears once in each direction.
    fn assert_closed(m: &TriMesh) {
        let mut edges: HashMap<(u32, u32), i32> = HashMap::new();
        for f in &m.faces {
            for k in 0..3 {
                *edges.entry((f[k], f[(k + 1) % 3])).or_default() += 1;
            }
        }
        for (&(a, b), &c) in &edges {
            assert_eq!(c, 1, "edge {a}-{b} used {c} times");
            assert_eq!(edges.get(&(b, a)), Some(&1), "edge {a}-{b} has no twin");
        }
        assert_eq!(m.validate(), Ok(()));
    }

    #[test]
    fn primitives_are_closed_and_have_the_right_area() {
        let b = cuboid([0.5, 1.0, 1.5]);
        assert_closed(&b);
        assert!((b.area() - 2.0 * (1.0 * 2.0 + 1.0 * 3.0 + 2.0 * 3.0)).abs() < 1e-5);
        let c = cylinder(1.0, 2.0, 256);
        assert_closed(&c);
        let exact = 2.0 * std::f64::consts::PI * 2.0 + 2.0 * std::f64::consts::PI;
        assert!((c.area() - exact).abs() / exact < 1e-3);
        assert_closed(&frustum(0.5, 0.2, 1.0, 16));
        assert_closed(&sphere(1.0, 16));
        assert_closed(&torus(1.0, 0.2, 24, 12));
    }

    #[test]
    fn rod_connects_its_end_points() {
        let m = rod([0.0, 0.0, 0.0], [1.0, 1.0, 0.0], 0.05, 12);
        let (lo, hi) = crate::geometry::bbox(&m.vertices);
        assert!(lo[0] < 0.0 && hi[0] > 1.0 && hi[1] > 1.0 && lo[1] < 0.0);
        assert!(hi[2] <= 0.0501 && lo[2] >= -0.0501);
    }
}
