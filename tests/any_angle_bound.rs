//! The exported path with `smoothing: line-of-sight` against an exact any-angle lower bound, on
//! every bundled real-terrain mission: exported length ≤ 1.005 × bound.
//!
//! **The bound.** A leg is legal when no obstacle cell's square comes within
//! `MARGIN_CELLS − GRAZE_TOLERANCE_CELLS` = 0.49 cells of it and it stays that far from the grid's
//! outside (`antplan::mission::corridor`). So the true obstacle of a blocked cell is its square
//! widened by r = 0.49 (a rounded square: 1.98 cells across, corners rounded with radius r), and the
//! outside of the grid shrinks the free space to the rectangle [r, rows − r] × [r, cols − r].
//! Here each rounded square is replaced by the octagon inscribed in it (every rounded corner cut by
//! the chord between the ends of its arc). The octagons lie inside the true obstacles, so the
//! shortest path among them is no longer than the shortest legal path through any points, cell
//! centres or not: a true lower bound. It is found exactly, as a shortest path in the visibility
//! graph of the octagons' exposed vertices (the chord ends at grid corners shared by one blocked
//! cell and three free ones: every other vertex of the octagons' union is a concave one that no
//! shortest path bends at), with Dijkstra (A* with the straight-line distance) and lazily built
//! edges, kept only when tangent to the octagon at both ends (a shortest path only bends around an
//! obstacle). Lengths are ground metres with the grid's cell size east and north. The visibility
//! test treats a segment as crossing an octagon only when it goes more than 1e-7 cells deep (so
//! legs along edges and through vertices are allowed), which only lowers the bound further.
//!
//! Run with `--nocapture` to print the README's table rows.

use std::cmp::Reverse;
use std::collections::BinaryHeap;
use std::path::Path;

use antplan::mission::corridor::{GRAZE_TOLERANCE_CELLS, MARGIN_CELLS};
use antplan::mission::{pipeline, MissionFile, Smoothing};
use antplan::terrain::{self, Grid};

const R: f64 = MARGIN_CELLS - GRAZE_TOLERANCE_CELLS;
const DEPTH_EPS: f64 = 1e-7;

/// A point in cell coordinates (row, col), as in `antplan::mission::corridor::GridPoint`.
type P = (f64, f64);

struct Metric {
    east_m: f64,
    north_m: f64,
}

impl Metric {
    fn d(&self, a: P, b: P) -> f64 {
        ((b.0 - a.0) * self.north_m).hypot((b.1 - a.1) * self.east_m)
    }
}

/// A node of the visibility graph: a point and, for an octagon vertex, its two neighbours on the
/// octagon (for the tangency test).
struct Node {
    p: P,
    around: Option<(P, P)>,
}

struct Obstacles<'a> {
    grid: &'a Grid,
    /// Per cell: a blocked cell within its 3 × 3 neighbourhood.
    near: Vec<bool>,
}

impl<'a> Obstacles<'a> {
    fn new(grid: &'a Grid) -> Self {
        let (rows, cols) = (grid.rows(), grid.cols());
        let mut near = vec![false; grid.len()];
        for i in (0..grid.len()).filter(|i| grid.obstacles()[*i]) {
            let (r, c) = (i / cols, i % cols);
            for rr in r.saturating_sub(1)..=(r + 1).min(rows - 1) {
                for cc in c.saturating_sub(1)..=(c + 1).min(cols - 1) {
                    near[rr * cols + cc] = true;
                }
            }
        }
        Self { grid, near }
    }

    fn blocked(&self, r: isize, c: isize) -> bool {
        let (rows, cols) = (self.grid.rows() as isize, self.grid.cols() as isize);
        !(0..rows).contains(&r)
            || !(0..cols).contains(&c)
            || self.grid.obstacles()[(r * cols + c) as usize]
    }

    fn in_rect(&self, p: P) -> bool {
        let (rows, cols) = (self.grid.rows() as f64, self.grid.cols() as f64);
        p.0 >= R - 1e-12 && p.0 <= rows - R + 1e-12 && p.1 >= R - 1e-12 && p.1 <= cols - R + 1e-12
    }

    /// The exposed octagon vertices.
    fn nodes(&self) -> Vec<Node> {
        let cols = self.grid.cols();
        let mut out = Vec::new();
        for i in (0..self.grid.len()).filter(|i| self.grid.obstacles()[*i]) {
            let (r, c) = ((i / cols) as isize, (i % cols) as isize);
            // Each corner: its point and the outward diagonal (sy, sx).
            for (sy, sx) in [(-1isize, -1isize), (-1, 1), (1, -1), (1, 1)] {
                let (py, px) = (r + (sy + 1) / 2, c + (sx + 1) / 2);
                // The four cells around the corner: only this one blocked.
                let others = [(r + sy, c), (r, c + sx), (r + sy, c + sx)];
                if others.iter().any(|(rr, cc)| self.blocked(*rr, *cc)) {
                    continue;
                }
                let (py, px, fy, fx) = (py as f64, px as f64, sy as f64, sx as f64);
                let a = (py + fy * R, px);
                let b = (py, px + fx * R);
                for (v, around) in [
                    (a, (b, (py + fy * R, px - fx))),
                    (b, (a, (py - fy, px + fx * R))),
                ] {
                    if self.in_rect(v) && !self.inside_any(v) {
                        out.push(Node {
                            p: v,
                            around: Some(around),
                        });
                    }
                }
            }
        }
        out
    }

    /// Whether `p` is strictly inside some octagon (deeper than `DEPTH_EPS`).
    fn inside_any(&self, p: P) -> bool {
        let (r, c) = (p.0.floor() as isize, p.1.floor() as isize);
        (r - 2..=r + 2).any(|rr| {
            (c - 2..=c + 2).any(|cc| {
                rr >= 0
                    && cc >= 0
                    && (rr as usize) < self.grid.rows()
                    && (cc as usize) < self.grid.cols()
                    && self.blocked(rr, cc)
                    && crosses_octagon(p, p, rr as f64, cc as f64)
            })
        })
    }

    /// Whether the segment stays out of every octagon's interior (and in the free rectangle, which
    /// holds because both ends do and it is convex).
    fn sees(&self, a: P, b: P) -> bool {
        let (rows, cols) = (self.grid.rows(), self.grid.cols());
        let (dy, dx) = (b.0 - a.0, b.1 - a.1);
        // Samples a quarter cell apart on the longer axis: every cell whose octagon (within 0.49 of
        // its square) the segment meets is in the 3 × 3 neighbourhood of a sample's cell.
        let n = ((dy.abs().max(dx.abs()) * 4.0).ceil() as usize).max(1);
        let mut last = usize::MAX;
        for k in 0..=n {
            let t = k as f64 / n as f64;
            let r = ((a.0 + dy * t).floor().max(0.0) as usize).min(rows - 1);
            let c = ((a.1 + dx * t).floor().max(0.0) as usize).min(cols - 1);
            let i = r * cols + c;
            if i == last || !self.near[i] {
                continue;
            }
            last = i;
            for rr in r.saturating_sub(1)..=(r + 1).min(rows - 1) {
                for cc in c.saturating_sub(1)..=(c + 1).min(cols - 1) {
                    if self.grid.obstacles()[rr * cols + cc]
                        && crosses_octagon(a, b, rr as f64, cc as f64)
                    {
                        return false;
                    }
                }
            }
        }
        true
    }
}

/// Cyrus–Beck: whether the segment `a`–`b` meets the interior of the octagon of the cell at
/// (`y0`, `x0`) shrunk by `DEPTH_EPS` (for a point, `a == b`: whether it lies inside).
fn crosses_octagon(a: P, b: P, y0: f64, x0: f64) -> bool {
    let (y1, x1) = (y0 + 1.0, x0 + 1.0);
    // Half-planes n·(y, x) ≤ c.
    let planes = [
        ((-1.0, 0.0), -(y0 - R)),
        ((1.0, 0.0), y1 + R),
        ((0.0, -1.0), -(x0 - R)),
        ((0.0, 1.0), x1 + R),
        ((-1.0, -1.0), -(y0 + x0 - R)),
        ((-1.0, 1.0), -(y0 - x1 - R)),
        ((1.0, 1.0), y1 + x1 + R),
        ((1.0, -1.0), y1 - x0 + R),
    ];
    let (mut t0, mut t1) = (0.0f64, 1.0f64);
    let d = (b.0 - a.0, b.1 - a.1);
    for ((ny, nx), c) in planes {
        let norm = f64::hypot(ny, nx);
        let room = c - DEPTH_EPS * norm - (ny * a.0 + nx * a.1);
        let rate = ny * d.0 + nx * d.1;
        if rate == 0.0 {
            if room <= 0.0 {
                return false;
            }
        } else if rate > 0.0 {
            t1 = t1.min(room / rate);
        } else {
            t0 = t0.max(room / rate);
        }
        if t0 > t1 {
            return false;
        }
    }
    a == b || t1 - t0 > 1e-12
}

/// Whether the line through `u` and `v` supports the octagon at `u`: `u`'s two neighbours on it
/// lie on the same closed side.
fn tangent(u: &Node, v: P) -> bool {
    let Some((p, q)) = u.around else {
        return true;
    };
    let side = |w: P| (v.0 - u.p.0) * (w.1 - u.p.1) - (v.1 - u.p.1) * (w.0 - u.p.0);
    let (s, t) = (side(p), side(q));
    !(s > 1e-12 && t < -1e-12 || s < -1e-12 && t > 1e-12)
}

/// The shortest path from `start` to `goal` among the octagons, in metres, considering only
/// nodes within the ellipse of paths no longer than `upper_m`. `None` when the goal is not reached.
fn lower_bound_m(grid: &Grid, start: P, goal: P, upper_m: f64) -> Option<f64> {
    let (east_m, north_m) = grid.cell_size_m().unwrap_or((1.0, 1.0));
    let m = Metric { east_m, north_m };
    let obs = Obstacles::new(grid);
    let mut nodes: Vec<Node> = vec![
        Node {
            p: start,
            around: None,
        },
        Node {
            p: goal,
            around: None,
        },
    ];
    let limit = upper_m * (1.0 + 1e-9);
    nodes.extend(
        obs.nodes()
            .into_iter()
            .filter(|n| m.d(start, n.p) + m.d(n.p, goal) <= limit),
    );
    let n = nodes.len();
    let mut g = vec![f64::INFINITY; n];
    let mut done = vec![false; n];
    let mut open = BinaryHeap::new();
    g[0] = 0.0;
    open.push(Reverse((m.d(start, goal).to_bits(), 0usize)));
    while let Some(Reverse((_, u))) = open.pop() {
        if done[u] {
            continue;
        }
        done[u] = true;
        if u == 1 {
            return Some(g[1]);
        }
        for v in 0..n {
            if done[v] {
                continue;
            }
            let cand = g[u] + m.d(nodes[u].p, nodes[v].p);
            if cand >= g[v] || cand + m.d(nodes[v].p, goal) > limit {
                continue;
            }
            if !tangent(&nodes[u], nodes[v].p) || !tangent(&nodes[v], nodes[u].p) {
                continue;
            }
            if obs.sees(nodes[u].p, nodes[v].p) {
                g[v] = cand;
                open.push(Reverse(((cand + m.d(nodes[v].p, goal)).to_bits(), v)));
            }
        }
    }
    None
}

fn load_mission(name: &str) -> (MissionFile, Grid) {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let mpath = root.join("missions").join(format!("{name}.yaml"));
    let mut file = MissionFile::from_yaml(&std::fs::read_to_string(&mpath).unwrap()).unwrap();
    file.smoothing = Smoothing::LineOfSight;
    file.resolve_defaults();
    let tpath = mpath.parent().unwrap().join(&file.terrain);
    let dir = tpath.parent().unwrap().to_path_buf();
    let tname = tpath.file_name().unwrap().to_string_lossy().into_owned();
    let bytes = std::fs::read(&tpath).unwrap();
    let grid = terrain::load(&tname, &bytes, &mut |p: &str| std::fs::read(dir.join(p))).unwrap();
    (file, grid)
}

/// Plans and exports `name` with line-of-sight smoothing; returns (exported m, bound m).
fn measure(name: &str) -> (f64, f64, usize) {
    let (file, grid) = load_mission(name);
    let planned = pipeline::run(&file, grid).expect("plans and builds");
    let grid = &planned.prepared.grid;
    let georef = grid.georef().expect("a real DEM is georeferenced");
    let (east_m, north_m) = grid.cell_size_m().unwrap();
    let m = Metric { east_m, north_m };
    let pts: Vec<P> = planned
        .built
        .waypoints
        .iter()
        .map(|w| georef.to_cell_coords(w.position))
        .collect();
    let exported: f64 = pts.windows(2).map(|w| m.d(w[0], w[1])).sum();
    let centre = |c: antplan::terrain::Cell| (c.row as f64 + 0.5, c.col as f64 + 0.5);
    let (s, t) = (
        centre(planned.prepared.start),
        centre(planned.prepared.goal),
    );
    let bound = lower_bound_m(grid, s, t, exported).expect("the exported path is no shorter");
    println!(
        "| {name} | {exported:.0} m ({} waypoints) | {bound:.0} m | {:.4} |",
        pts.len(),
        exported / bound
    );
    assert!(
        bound <= exported + 1e-6,
        "{name}: bound {bound} > {exported}"
    );
    assert!(bound >= m.d(s, t) - 1e-6);
    (exported, bound, pts.len())
}

#[test]
fn the_bound_of_one_obstacle_by_hand() {
    // 5 × 9 flat cells, one obstacle in the middle of row 2: around its octagon over the top (or
    // the bottom): to the chord end (1.51, 4), along the top edge to (1.51, 5), down to the goal.
    let mut g = Grid::flat(5, 9);
    g.set_blocked(antplan::terrain::Cell::new(2, 4), true);
    let b = lower_bound_m(&g, (2.5, 0.5), (2.5, 8.5), 100.0).unwrap();
    let expect = 2.0 * (2.5 - (2.0 - R)).hypot(3.5) + 1.0;
    assert!((b - expect).abs() < 1e-9, "{b} vs {expect}");
    // Without the obstacle: the straight line.
    let open = Grid::flat(5, 9);
    assert!((lower_bound_m(&open, (2.5, 0.5), (2.5, 8.5), 100.0).unwrap() - 8.0).abs() < 1e-12);
    // A wall across the whole grid: no way through.
    let mut wall = Grid::flat(5, 9);
    for r in 0..5 {
        wall.set_blocked(antplan::terrain::Cell::new(r, 4), true);
    }
    assert_eq!(lower_bound_m(&wall, (2.5, 0.5), (2.5, 8.5), 100.0), None);
}

#[test]
fn exported_paths_are_within_half_a_percent_of_the_any_angle_bound() {
    println!("| mission | export, line-of-sight | lower bound | ratio |");
    for name in ["alps-valley", "bigtujunga-200", "bigtujunga-valley"] {
        let (exported, bound, _) = measure(name);
        assert!(
            exported <= 1.005 * bound,
            "{name}: exported {exported:.1} m is {:.2} % above the bound {bound:.1} m",
            100.0 * (exported / bound - 1.0)
        );
    }
}
