//! Meshes and point clouds seen from a fixed three-quarter view (35° around the vertical y
//! axis, 25° from above; PartNet is y-up), orthographic, fitted to the image. Triangles are
//! rasterised with a z-buffer and shaded by the angle between their normal and a light over
//! the viewer's left shoulder; points are square splats shaded by depth.

use image::{Rgb, RgbImage};

/// Something to draw.
#[derive(Debug, Clone)]
pub enum Item {
    /// A triangle mesh in one colour.
    Mesh {
        /// Vertex positions.
        vertices: Vec<[f32; 3]>,
        /// Vertex indices, three per triangle.
        triangles: Vec<[u32; 3]>,
        /// Base colour.
        colour: Rgb<u8>,
    },
    /// A point cloud in one colour.
    Points {
        /// Positions.
        points: Vec<[f32; 3]>,
        /// Base colour.
        colour: Rgb<u8>,
    },
}

/// A set of items drawn together (one camera fitted to all of them).
#[derive(Debug, Clone, Default)]
pub struct Scene {
    /// The items.
    pub items: Vec<Item>,
}

/// The background colour.
pub const BACKGROUND: Rgb<u8> = Rgb([255, 255, 255]);

fn view([x, y, z]: [f32; 3]) -> [f32; 3] {
    let (sa, ca) = 35f32.to_radians().sin_cos();
    let (se, ce) = 25f32.to_radians().sin_cos();
    // Turn around y, then tilt around x so the camera looks down; z points at the viewer.
    let (x1, z1) = (ca * x + sa * z, -sa * x + ca * z);
    [x1, ce * y - se * z1, se * y + ce * z1]
}

fn shade(c: Rgb<u8>, k: f32) -> Rgb<u8> {
    Rgb(c.0.map(|v| (v as f32 * k).round().clamp(0.0, 255.0) as u8))
}

fn sub(a: [f32; 3], b: [f32; 3]) -> [f32; 3] {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}

fn cross(a: [f32; 3], b: [f32; 3]) -> [f32; 3] {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}

impl Scene {
    /// An empty scene.
    pub fn new() -> Self {
        Scene::default()
    }

    /// Adds an item.
    pub fn push(&mut self, item: Item) -> &mut Self {
        self.items.push(item);
        self
    }

    fn view_points(&self) -> impl Iterator<Item = [f32; 3]> + '_ {
        self.items
            .iter()
            .flat_map(|it| match it {
                Item::Mesh { vertices, .. } => vertices.iter(),
                Item::Points { points, .. } => points.iter(),
            })
            .filter(|p| p.iter().all(|v| v.is_finite()))
            .map(|&p| view(p))
    }

    /// Renders the scene at `width × height` on a white background.
    pub fn render(&self, width: u32, height: u32) -> RgbImage {
        let mut img = RgbImage::from_pixel(width, height, BACKGROUND);
        let (mut lo, mut hi) = ([f32::INFINITY; 3], [f32::NEG_INFINITY; 3]);
        for p in self.view_points() {
            for a in 0..3 {
                lo[a] = lo[a].min(p[a]);
                hi[a] = hi[a].max(p[a]);
            }
        }
        if lo[0] > hi[0] {
            return img;
        }
        let extent = (hi[0] - lo[0]).max(hi[1] - lo[1]).max(1e-6);
        let scale = 0.9 * width.min(height) as f32 / extent;
        let (cx, cy) = ((lo[0] + hi[0]) / 2.0, (lo[1] + hi[1]) / 2.0);
        let (w2, h2) = (width as f32 / 2.0, height as f32 / 2.0);
        let screen = |p: [f32; 3]| [w2 + (p[0] - cx) * scale, h2 - (p[1] - cy) * scale, p[2]];
        let mut depth = vec![f32::NEG_INFINITY; (width * height) as usize];
        let light = {
            let l = [-0.4f32, 0.6, 1.0];
            let n = (l[0] * l[0] + l[1] * l[1] + l[2] * l[2]).sqrt();
            l.map(|v| v / n)
        };
        let zspan = (hi[2] - lo[2]).max(1e-6);
        for item in &self.items {
            match item {
                Item::Mesh {
                    vertices,
                    triangles,
                    colour,
                } => {
                    let vs: Vec<[f32; 3]> = vertices.iter().map(|&v| view(v)).collect();
                    for t in triangles {
                        let Some(tri) = t
                            .iter()
                            .map(|&i| vs.get(i as usize).copied())
                            .collect::<Option<Vec<_>>>()
                        else {
                            continue;
                        };
                        let n = cross(sub(tri[1], tri[0]), sub(tri[2], tri[0]));
                        let len = (n[0] * n[0] + n[1] * n[1] + n[2] * n[2]).sqrt();
                        if len.is_nan() || len <= 0.0 {
                            continue;
                        }
                        let lambert =
                            ((n[0] * light[0] + n[1] * light[1] + n[2] * light[2]) / len).abs();
                        let c = shade(*colour, 0.35 + 0.65 * lambert);
                        let s = [screen(tri[0]), screen(tri[1]), screen(tri[2])];
                        fill_triangle(&mut img, &mut depth, s, c);
                    }
                }
                Item::Points { points, colour } => {
                    let r = (width.min(height) / 200).max(1) as i64;
                    for p in points.iter().filter(|p| p.iter().all(|v| v.is_finite())) {
                        let v = view(*p);
                        let s = screen(v);
                        let c = shade(*colour, 0.55 + 0.45 * (v[2] - lo[2]) / zspan);
                        let (x0, y0) = (s[0].round() as i64, s[1].round() as i64);
                        for y in y0 - r..=y0 + r {
                            for x in x0 - r..=x0 + r {
                                plot(&mut img, &mut depth, x, y, s[2], c);
                            }
                        }
                    }
                }
            }
        }
        img
    }
}

fn plot(img: &mut RgbImage, depth: &mut [f32], x: i64, y: i64, z: f32, c: Rgb<u8>) {
    let (w, h) = (img.width() as i64, img.height() as i64);
    if x < 0 || y < 0 || x >= w || y >= h {
        return;
    }
    let i = (y * w + x) as usize;
    if z > depth[i] {
        depth[i] = z;
        img.put_pixel(x as u32, y as u32, c);
    }
}

fn fill_triangle(img: &mut RgbImage, depth: &mut [f32], s: [[f32; 3]; 3], c: Rgb<u8>) {
    let edge = |a: [f32; 3], b: [f32; 3], x: f32, y: f32| {
        (b[0] - a[0]) * (y - a[1]) - (b[1] - a[1]) * (x - a[0])
    };
    let area = edge(s[0], s[1], s[2][0], s[2][1]);
    if area.abs() < 1e-9 {
        return;
    }
    let (w, h) = (img.width() as f32, img.height() as f32);
    let x0 = s
        .iter()
        .map(|p| p[0])
        .fold(f32::INFINITY, f32::min)
        .floor()
        .max(0.0) as i64;
    let x1 = s
        .iter()
        .map(|p| p[0])
        .fold(f32::NEG_INFINITY, f32::max)
        .ceil()
        .min(w - 1.0) as i64;
    let y0 = s
        .iter()
        .map(|p| p[1])
        .fold(f32::INFINITY, f32::min)
        .floor()
        .max(0.0) as i64;
    let y1 = s
        .iter()
        .map(|p| p[1])
        .fold(f32::NEG_INFINITY, f32::max)
        .ceil()
        .min(h - 1.0) as i64;
    for y in y0..=y1 {
        for x in x0..=x1 {
            let (px, py) = (x as f32 + 0.5, y as f32 + 0.5);
            let (b0, b1, b2) = (
                edge(s[1], s[2], px, py) / area,
                edge(s[2], s[0], px, py) / area,
                edge(s[0], s[1], px, py) / area,
            );
            if b0 >= 0.0 && b1 >= 0.0 && b2 >= 0.0 {
                plot(
                    img,
                    depth,
                    x,
                    y,
                    b0 * s[0][2] + b1 * s[1][2] + b2 * s[2][2],
                    c,
                );
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn quad(z: f32, colour: Rgb<u8>) -> Item {
        // A square facing the camera at depth z (built in view space, mapped back to world).
        let (sa, ca) = 35f32.to_radians().sin_cos();
        let (se, ce) = 25f32.to_radians().sin_cos();
        let world = |[x, y, z]: [f32; 3]| {
            // Inverse of `view`: untilt, then unturn.
            let (y1, z1) = (ce * y + se * z, -se * y + ce * z);
            [ca * x - sa * z1, y1, sa * x + ca * z1]
        };
        let vertices = [
            [-1.0, -1.0, z],
            [1.0, -1.0, z],
            [1.0, 1.0, z],
            [-1.0, 1.0, z],
        ]
        .map(world)
        .to_vec();
        Item::Mesh {
            vertices,
            triangles: vec![[0, 1, 2], [0, 2, 3]],
            colour,
        }
    }

    #[test]
    fn the_nearer_surface_hides_the_farther_one_whatever_the_order() {
        let (red, blue) = (Rgb([255, 0, 0]), Rgb([0, 0, 255]));
        for order in [[0.0, 1.0], [1.0, 0.0]] {
            let mut s = Scene::new();
            s.push(quad(order[0], if order[0] > order[1] { red } else { blue }));
            s.push(quad(order[1], if order[1] > order[0] { red } else { blue }));
            let img = s.render(64, 64);
            let centre = img.get_pixel(32, 32).0;
            // Facing the light head-on-ish: red channel shaded, no blue.
            assert!(centre[0] > 100 && centre[2] == 0, "{centre:?}");
        }
    }

    #[test]
    fn view_is_a_rotation() {
        let p = [0.3, -0.7, 0.2];
        let v = view(p);
        let n = |a: [f32; 3]| (a[0] * a[0] + a[1] * a[1] + a[2] * a[2]).sqrt();
        assert!((n(p) - n(v)).abs() < 1e-6);
        // y-up: a point straight up stays in the upper half of the picture.
        assert!(view([0.0, 1.0, 0.0])[1] > 0.0);
    }

    #[test]
    fn empty_and_non_finite_input_leave_a_white_picture() {
        let mut s = Scene::new();
        s.push(Item::Points {
            points: vec![[f32::NAN, 0.0, 0.0]],
            colour: Rgb([0, 0, 0]),
        });
        assert!(s.render(16, 16).pixels().all(|p| *p == BACKGROUND));
        let mut s = Scene::new();
        s.push(Item::Points {
            points: vec![[0.0, 0.0, 0.0], [1.0, 1.0, 1.0]],
            colour: Rgb([0, 0, 0]),
        });
        assert!(s.render(16, 16).pixels().any(|p| *p != BACKGROUND));
    }
}
