//! `completion.html`: one self-contained page with an orbiting 3-D view of a completion —
//! the given parts grey, each added part in its own colour with its score, the other
//! candidates beside the assembly (hideable), the user's up axis up.
//!
//! The view is three.js (0.179.1, MIT; `assets/three-0.179.1/VENDOR.md` gives its source and
//! checksums), inlined: the page needs no network and opens from disk. The library's modules
//! are loaded from `blob:` URLs made from inline text, so their `import` specifiers are
//! rewritten to those URLs. Meshes above [`TRIANGLE_BUDGET`] triangles in all are reduced by
//! vertex clustering, so a page of a large assembly stays a few MB.

use std::fmt::Write as _;

use fit_data::axes::UpAxis;
use fit_data::mesh::TriMesh;

const THREE_CORE: &str = include_str!("../../assets/three-0.179.1/three.core.min.js");
const THREE_MODULE: &str = include_str!("../../assets/three-0.179.1/three.module.min.js");
const ORBIT_CONTROLS: &str = include_str!("../../assets/three-0.179.1/OrbitControls.js");

/// Most triangles the page carries in all (about 60 bytes each in the page's JSON).
pub const TRIANGLE_BUDGET: usize = 60_000;

/// The colours of added parts, in order (distinct hues, none grey).
pub const ADDED_COLOURS: [[u8; 3]; 6] = [
    [230, 25, 75],
    [60, 180, 75],
    [67, 99, 216],
    [245, 130, 49],
    [145, 30, 180],
    [66, 212, 244],
];

/// The given parts' colour.
pub const GIVEN_COLOUR: [u8; 3] = [170, 170, 170];

/// The colour of candidates not chosen (drawn pale and half transparent).
pub const OTHER_COLOUR: [u8; 3] = [205, 205, 205];

/// Each part's colour (sRGB): given parts grey, the added parts [`ADDED_COLOURS`] in turn,
/// the others pale. The page and `completed.glb` both colour parts by it.
pub fn colours(parts: &[ViewPart]) -> Vec<[u8; 3]> {
    let mut added = 0;
    parts
        .iter()
        .map(|p| match p.role {
            Role::Given => GIVEN_COLOUR,
            Role::Added(_) => {
                added += 1;
                ADDED_COLOURS[(added - 1) % ADDED_COLOURS.len()]
            }
            Role::Other(_) => OTHER_COLOUR,
        })
        .collect()
}

/// What a part is in the view.
#[derive(Debug, Clone, PartialEq)]
pub enum Role {
    /// A part of the user's assembly.
    Given,
    /// A chosen candidate at its predicted place, with its score.
    Added(f32),
    /// A candidate not chosen, with its score (drawn beside the assembly).
    Other(f32),
}

/// One part of the view, in the user's frame and units.
#[derive(Debug, Clone)]
pub struct ViewPart {
    /// Its name (the object's in the user's file).
    pub name: String,
    /// Given, added or not chosen.
    pub role: Role,
    /// The mesh.
    pub mesh: TriMesh,
}

/// `mesh` with at most about `budget` triangles: vertices snapped to a grid (cell size from
/// the mesh's box) and merged, degenerate triangles dropped, the grid coarsened until the
/// count fits. A mesh within the budget is returned as it is.
pub fn reduce(mesh: &TriMesh, budget: usize) -> TriMesh {
    if mesh.faces.len() <= budget.max(1) || mesh.vertices.is_empty() {
        return mesh.clone();
    }
    let (lo, hi) = fit_data::geometry::bbox(&mesh.vertices);
    let extent = (0..3)
        .map(|i| hi[i] - lo[i])
        .fold(0.0f32, f32::max)
        .max(1e-9);
    let mut cells = 256usize;
    loop {
        let size = extent / cells as f32;
        let mut index = std::collections::HashMap::<[i64; 3], u32>::new();
        let mut sums: Vec<([f64; 3], u32)> = Vec::new();
        let remap: Vec<u32> = mesh
            .vertices
            .iter()
            .map(|v| {
                let key = [0, 1, 2].map(|i| ((v[i] - lo[i]) / size).floor() as i64);
                let id = *index.entry(key).or_insert_with(|| {
                    sums.push(([0.0; 3], 0));
                    (sums.len() - 1) as u32
                });
                let s = &mut sums[id as usize];
                (0..3).for_each(|i| s.0[i] += f64::from(v[i]));
                s.1 += 1;
                id
            })
            .collect();
        let mut seen = std::collections::HashSet::new();
        let faces: Vec<[u32; 3]> = mesh
            .faces
            .iter()
            .map(|f| f.map(|i| remap[i as usize]))
            .filter(|f| f[0] != f[1] && f[1] != f[2] && f[0] != f[2])
            .filter(|f| {
                let mut key = *f;
                key.sort_unstable();
                seen.insert(key)
            })
            .collect();
        if faces.len() <= budget || cells <= 4 {
            let vertices = sums
                .iter()
                .map(|(s, n)| [0, 1, 2].map(|i| (s[i] / f64::from(*n)) as f32))
                .collect();
            return TriMesh { vertices, faces };
        }
        cells /= 2;
    }
}

fn hex(c: [u8; 3]) -> String {
    format!("#{:02x}{:02x}{:02x}", c[0], c[1], c[2])
}

/// JSON string literal (quotes, backslashes, control characters and `<` escaped, so the text
/// cannot close the page's script element).
fn json_str(s: &str) -> String {
    let mut out = String::from("\"");
    for ch in s.chars() {
        match ch {
            '"' => out.push_str("\\\""),
            '\\' => out.push_str("\\\\"),
            '<' => out.push_str("\\u003c"),
            c if (c as u32) < 0x20 => {
                let _ = write!(out, "\\u{:04x}", c as u32);
            }
            c => out.push(c),
        }
    }
    out.push('"');
    out
}

/// The parts as the page's JSON: name, role, score, colour, flat positions and indices.
fn parts_json(parts: &[ViewPart]) -> String {
    let total: usize = parts.iter().map(|p| p.mesh.faces.len()).sum();
    let mut s = String::from("[");
    for (i, (p, colour)) in parts.iter().zip(colours(parts)).enumerate() {
        // Each part gets its share of the budget by its own size.
        let budget = if total > TRIANGLE_BUDGET {
            (TRIANGLE_BUDGET * p.mesh.faces.len() / total).max(12)
        } else {
            usize::MAX
        };
        let mesh = reduce(&p.mesh, budget);
        let (role, score) = match p.role {
            Role::Given => ("given", None),
            Role::Added(sc) => ("added", Some(sc)),
            Role::Other(sc) => ("other", Some(sc)),
        };
        if i > 0 {
            s.push(',');
        }
        let _ = write!(
            s,
            "{{\"name\":{},\"role\":\"{role}\",\"score\":{},\"colour\":\"{}\",\"positions\":[",
            json_str(&p.name),
            score.map_or("null".into(), |v| format!("{v:.3}")),
            hex(colour)
        );
        for (j, v) in mesh.vertices.iter().enumerate() {
            if j > 0 {
                s.push(',');
            }
            let _ = write!(s, "{},{},{}", v[0], v[1], v[2]);
        }
        s.push_str("],\"indices\":[");
        for (j, f) in mesh.faces.iter().enumerate() {
            if j > 0 {
                s.push(',');
            }
            let _ = write!(s, "{},{},{}", f[0], f[1], f[2]);
        }
        s.push_str("]}");
    }
    s.push(']');
    s
}

/// The page (see the module docs). `up` is the user's up axis; `title` heads the legend.
pub fn page(parts: &[ViewPart], up: UpAxis, title: &str) -> String {
    // `+ 0.0` turns a negative zero into 0, so the page reads [0,0,1], not [0,-0,1].
    let up_vec = up.from_training(&[0.0, 1.0, 0.0]).map(|v| v + 0.0);
    let mut s = String::with_capacity(THREE_CORE.len() + THREE_MODULE.len() + 200_000);
    s.push_str(
        "<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n\
         <meta name=\"viewport\" content=\"width=device-width, initial-scale=1\">\n",
    );
    let _ = writeln!(s, "<title>{}</title>", title.replace('<', "&lt;"));
    s.push_str(
        "<style>html,body{margin:0;height:100%;overflow:hidden;background:#fff;\
         font:14px system-ui,sans-serif}#legend{position:absolute;top:8px;left:8px;\
         background:rgba(255,255,255,.9);padding:8px 10px;border:1px solid #ccc;\
         border-radius:4px;max-width:40%}#legend .sw{display:inline-block;width:12px;\
         height:12px;margin-right:6px;vertical-align:-1px;border:1px solid #888}\
         #legend h1{font-size:15px;margin:0 0 6px}</style>\n</head>\n<body>\n\
         <div id=\"legend\"></div>\n",
    );
    // The library, as inert text; `</script` cannot occur in it (checked by a test).
    for (id, text) in [
        ("three-core", THREE_CORE),
        ("three-module", THREE_MODULE),
        ("orbit-controls", ORBIT_CONTROLS),
    ] {
        let _ = writeln!(s, "<script type=\"text/plain\" id=\"{id}\">{text}</script>");
    }
    let _ = writeln!(
        s,
        "<script>window.FIT_PARTS={};window.FIT_UP=[{},{},{}];window.FIT_TITLE={};</script>",
        parts_json(parts),
        up_vec[0],
        up_vec[1],
        up_vec[2],
        json_str(title)
    );
    s.push_str(VIEWER_JS);
    s.push_str("</body>\n</html>\n");
    s
}

/// The viewer: loads the inline modules, builds one mesh per part, frames the assembly.
const VIEWER_JS: &str = r#"<script type="module">
const text = (id) => document.getElementById(id).textContent;
const url = (src) => URL.createObjectURL(new Blob([src], { type: "text/javascript" }));
const coreUrl = url(text("three-core"));
const threeUrl = url(text("three-module").replaceAll("./three.core.min.js", coreUrl));
const THREE = await import(threeUrl);
const { OrbitControls } = await import(
  url(text("orbit-controls").replace(/from\s*['"]three['"]/g, `from "${threeUrl}"`))
);

const parts = window.FIT_PARTS;
const up = new THREE.Vector3(...window.FIT_UP);
const renderer = new THREE.WebGLRenderer({ antialias: true, preserveDrawingBuffer: true });
renderer.setPixelRatio(window.devicePixelRatio);
renderer.setSize(window.innerWidth, window.innerHeight);
renderer.setClearColor(0xffffff);
document.body.appendChild(renderer.domElement);
const scene = new THREE.Scene();
scene.add(new THREE.HemisphereLight(0xffffff, 0x888888, 2.2));
const sun = new THREE.DirectionalLight(0xffffff, 1.6);
scene.add(sun);

const meshes = [];
const box = new THREE.Box3();
for (const p of parts) {
  const g = new THREE.BufferGeometry();
  g.setAttribute("position", new THREE.Float32BufferAttribute(p.positions, 3));
  g.setIndex(p.indices);
  g.computeBoundingBox();
  const m = new THREE.Mesh(g, new THREE.MeshStandardMaterial({
    color: p.colour, flatShading: true, roughness: 0.85, metalness: 0.0,
    transparent: p.role === "other", opacity: p.role === "other" ? 0.55 : 1.0,
    side: THREE.DoubleSide,
  }));
  m.userData = p;
  meshes.push(m);
  scene.add(m);
  if (p.role !== "other") box.union(g.boundingBox);
}
// The other candidates in a row beside the assembly, along the horizontal axis of the view.
const size = box.getSize(new THREE.Vector3());
const centre = box.getCenter(new THREE.Vector3());
const diag = Math.max(size.length(), 1e-9);
const side = Math.abs(up.x) > 0.5 ? new THREE.Vector3(0, 0, 1) : new THREE.Vector3(1, 0, 0);
let offset = box.max.dot(side) + 0.25 * diag;
for (const m of meshes.filter((m) => m.userData.role === "other")) {
  const b = m.geometry.boundingBox;
  const c = b.getCenter(new THREE.Vector3());
  const w = b.getSize(new THREE.Vector3()).dot(side);
  const move = centre.clone().sub(c);
  move.addScaledVector(side, offset + w / 2 - centre.dot(side));
  m.position.copy(move);
  offset += w + 0.1 * diag;
}

// Framed on everything shown: the assembly and the row of other candidates.
const all = box.clone();
for (const m of meshes) {
  if (m.userData.role === "other") all.union(m.geometry.boundingBox.clone().translate(m.position));
}
const view = all.getCenter(new THREE.Vector3());
const span = Math.max(all.getSize(new THREE.Vector3()).length(), diag);
const camera = new THREE.PerspectiveCamera(40, window.innerWidth / window.innerHeight, span / 100, span * 100);
camera.up.copy(up);
// The generator's furniture faces +Z (the training frame's front): look from the front, a
// little from the right and from above.
const front = new THREE.Vector3().crossVectors(side, up).normalize();
camera.position.copy(view).addScaledVector(front, 1.15 * span).addScaledVector(side, 0.3 * span)
  .addScaledVector(up, 0.45 * span);
sun.position.copy(camera.position).addScaledVector(up, span);
const controls = new OrbitControls(camera, renderer.domElement);
controls.target.copy(view);
controls.update();

const legend = document.getElementById("legend");
const esc = (s) => s.replace(/[&<>]/g, (c) => ({ "&": "&amp;", "<": "&lt;", ">": "&gt;" })[c]);
const given = parts.filter((p) => p.role === "given").length;
const others = parts.filter((p) => p.role === "other").length;
let html = `<h1>${esc(window.FIT_TITLE)}</h1>`;
html += `<div><span class="sw" style="background:#aaaaaa"></span>${given} given part(s)</div>`;
for (const p of parts.filter((p) => p.role === "added")) {
  html += `<div><span class="sw" style="background:${p.colour}"></span>added <b>${esc(p.name)}</b>, score ${p.score.toFixed(3)}</div>`;
}
if (others > 0) {
  html += `<label><input type="checkbox" id="others" checked> the other ${others} candidate(s)</label>`;
}
html += `<div style="color:#666;margin-top:4px">drag to turn, scroll to zoom</div>`;
legend.innerHTML = html;
const toggle = document.getElementById("others");
const render = () => renderer.render(scene, camera);
if (toggle) toggle.addEventListener("change", () => {
  for (const m of meshes) if (m.userData.role === "other") m.visible = toggle.checked;
  render();
});
controls.addEventListener("change", render);
window.addEventListener("resize", () => {
  camera.aspect = window.innerWidth / window.innerHeight;
  camera.updateProjectionMatrix();
  renderer.setSize(window.innerWidth, window.innerHeight);
  render();
});
render();
document.body.dataset.ready = "1";
</script>
"#;

#[cfg(test)]
mod tests {
    use super::*;

    fn cube(n: usize) -> TriMesh {
        // An n × n grid on each face of the unit cube: 12 n² triangles.
        let mut m = TriMesh::default();
        for axis in 0..3 {
            for side in [0.0f32, 1.0] {
                let base = m.vertices.len() as u32;
                for i in 0..=n {
                    for j in 0..=n {
                        let (a, b) = (i as f32 / n as f32, j as f32 / n as f32);
                        let mut v = [0.0; 3];
                        v[axis] = side;
                        v[(axis + 1) % 3] = a;
                        v[(axis + 2) % 3] = b;
                        m.vertices.push(v);
                    }
                }
                let w = (n + 1) as u32;
                for i in 0..n as u32 {
                    for j in 0..n as u32 {
                        let q = base + i * w + j;
                        m.faces.push([q, q + 1, q + w]);
                        m.faces.push([q + 1, q + w + 1, q + w]);
                    }
                }
            }
        }
        m
    }

    #[test]
    fn reduction_keeps_small_meshes_and_fits_large_ones_in_the_budget() {
        let small = cube(2);
        assert_eq!(reduce(&small, 1000).faces, small.faces);
        let big = cube(60);
        assert_eq!(big.faces.len(), 43_200);
        let r = reduce(&big, 5_000);
        assert!(
            r.faces.len() <= 5_000 && r.faces.len() > 500,
            "{}",
            r.faces.len()
        );
        // The shape stays: its box is the cube's within a grid cell.
        let (lo, hi) = fit_data::geometry::bbox(&r.vertices);
        assert!(lo.iter().all(|&v| v.abs() < 0.05) && hi.iter().all(|&v| (v - 1.0).abs() < 0.05));
        assert!(
            r.faces
                .iter()
                .flatten()
                .all(|&i| (i as usize) < r.vertices.len())
        );
    }

    #[test]
    fn the_library_cannot_close_its_script_element() {
        for text in [THREE_CORE, THREE_MODULE, ORBIT_CONTROLS] {
            assert!(!text.to_ascii_lowercase().contains("</script"));
        }
        assert!(THREE_MODULE.contains("\"./three.core.min.js\""));
        assert!(ORBIT_CONTROLS.contains("from 'three'"));
    }

    #[test]
    fn the_page_holds_every_part_with_its_role_and_colour() {
        let parts = vec![
            ViewPart {
                name: "seat</script>".into(),
                role: Role::Given,
                mesh: cube(1),
            },
            ViewPart {
                name: "leg".into(),
                role: Role::Added(0.875),
                mesh: cube(1),
            },
            ViewPart {
                name: "lamp shade".into(),
                role: Role::Other(0.125),
                mesh: cube(1),
            },
        ];
        let html = page(&parts, UpAxis::Z, "chair");
        assert!(html.contains("\"name\":\"seat\\u003c/script>\""));
        assert!(html.contains("\"role\":\"added\",\"score\":0.875,\"colour\":\"#e6194b\""));
        assert!(html.contains("\"role\":\"other\",\"score\":0.125"));
        // Z up: the training frame's +Y is the user's +Z.
        assert!(html.contains("window.FIT_UP=[0,0,1]"));
        assert!(!html.contains("<script src"));
    }
}
