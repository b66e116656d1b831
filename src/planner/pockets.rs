//! Pockets: the free cells that lie on no simple path from the start to the goal.
//!
//! An ant never enters a cell twice (its tabu list), so a cell behind a one-cell neck (a cut vertex)
//! that leads nowhere else can only be left the way it came in: every visit is a dead end the ant
//! must back out of. The refined colony closes the moves into such cells before any ant walks; the
//! paths an ant can complete are exactly the same, only the wasted steps are gone.
//!
//! A cell lies on some simple start–goal path if and only if it is in the same biconnected block as
//! the edge start–goal of the move graph with that edge added (Menger: in a 2-connected graph every
//! vertex is on a simple path between any two others). One iterative Tarjan depth-first search
//! finds that block in O(cells), without recursion.

/// No cell: the parent of the search's root.
const NONE: u32 = u32::MAX;

/// Per cell index: whether the cell lies on some simple path from `start` to `goal` over the moves of
/// `next` (a [`crate::planner::moves::neighbour_table`]; moves are symmetric). Cells the start cannot
/// reach are false; `start` and `goal` are always true.
pub(crate) fn on_simple_paths(next: &[[u32; 8]], start: usize, goal: usize) -> Vec<bool> {
    let n = next.len();
    let mut useful = vec![false; n];
    if start >= n || goal >= n {
        return useful;
    }
    useful[start] = true;
    useful[goal] = true;
    if start == goal {
        return useful;
    }
    // Neighbour k of v: the grid's eight moves, then (k = 8) the added edge between start and goal.
    let neighbour = |v: usize, k: usize| -> Option<usize> {
        match k {
            0..8 => {
                let w = next[v][k] as usize;
                (w < n).then_some(w)
            }
            _ if v == start => Some(goal),
            _ if v == goal => Some(start),
            _ => None,
        }
    };
    // Discovery times from 1 (0: not yet found) and low points.
    let mut disc = vec![0u32; n];
    let mut low = vec![0u32; n];
    // The search's path: (cell, parent, next neighbour to look at).
    let mut frames: Vec<(u32, u32, u8)> = vec![(start as u32, NONE, 0)];
    // Tree and back edges not yet assigned to a block.
    let mut edges: Vec<(u32, u32)> = Vec::new();
    let mut time = 1u32;
    disc[start] = time;
    low[start] = time;
    let is_st = |a: u32, b: u32| {
        let (a, b) = (a as usize, b as usize);
        (a == start && b == goal) || (a == goal && b == start)
    };
    while let Some(top) = frames.last_mut() {
        let (v, parent, k) = *top;
        let vi = v as usize;
        if k < 9 {
            top.2 += 1;
            let Some(w) = neighbour(vi, usize::from(k)) else {
                continue;
            };
            if disc[w] == 0 {
                edges.push((v, w as u32));
                time += 1;
                disc[w] = time;
                low[w] = time;
                frames.push((w as u32, v, 0));
            } else if w as u32 != parent && disc[w] < disc[vi] {
                edges.push((v, w as u32));
                low[vi] = low[vi].min(disc[w]);
            }
            continue;
        }
        frames.pop();
        let Some(&(u, _, _)) = frames.last() else {
            break;
        };
        let ui = u as usize;
        low[ui] = low[ui].min(low[vi]);
        if low[vi] >= disc[ui] {
            // u separates v's subtree: the edges pushed since (u, v) form one block.
            let at = edges
                .iter()
                .rposition(|&e| e == (u, v))
                .expect("the tree edge into v is on the stack");
            let block = &edges[at..];
            if block.iter().any(|&(a, b)| is_st(a, b)) {
                for &(a, b) in block {
                    useful[a as usize] = true;
                    useful[b as usize] = true;
                }
            }
            edges.truncate(at);
        }
    }
    useful
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::planner::moves::neighbour_table;
    use crate::terrain::{Cell, Grid};

    fn grid(rows: &[&str]) -> Grid {
        let (r, c) = (rows.len(), rows[0].len());
        let blocked = rows
            .iter()
            .flat_map(|s| s.bytes().map(|b| b == b'#'))
            .collect();
        Grid::new("g", r, c, vec![0.0; r * c], blocked, None).unwrap()
    }

    fn useful_map(rows: &[&str], start: Cell, goal: Cell) -> Vec<String> {
        let g = grid(rows);
        let u = on_simple_paths(&neighbour_table(&g), g.index(start), g.index(goal));
        (0..g.rows())
            .map(|r| {
                (0..g.cols())
                    .map(|c| {
                        let i = g.index(Cell::new(r, c));
                        match (g.is_blocked(Cell::new(r, c)), u[i]) {
                            (true, _) => '#',
                            (false, true) => '.',
                            (false, false) => 'x',
                        }
                    })
                    .collect()
            })
            .collect()
    }

    #[test]
    fn a_dead_end_corridor_behind_a_neck_is_a_pocket() {
        // A corridor along row 0 from the start to the goal; a pocket hangs below col 2 through a
        // one-cell neck, and another is walled off entirely.
        let rows = [
            ".....", //
            "##.##", //
            "#...#", //
            "#####", //
            "#.###",
        ];
        let map = useful_map(&rows, Cell::new(0, 0), Cell::new(0, 4));
        assert_eq!(map, [".....", "##x##", "#xxx#", "#####", "#x###"]);
    }

    #[test]
    fn every_cell_of_an_open_grid_is_useful() {
        let rows = ["....", "....", "...."];
        let map = useful_map(&rows, Cell::new(0, 0), Cell::new(2, 3));
        assert!(map.iter().all(|r| !r.contains('x')), "{map:?}");
    }

    #[test]
    fn a_ring_behind_a_neck_is_a_pocket_but_the_open_rows_on_the_way_are_not() {
        // Two open rows from the start to the goal (every cell on some simple path); a ring of
        // cells hangs below them through the one-cell neck at (2, 2).
        let rows = [
            ".....", //
            ".....", //
            "##.##", //
            "#...#", //
            "#.#.#", //
            "#...#", //
            "#####",
        ];
        let map = useful_map(&rows, Cell::new(0, 0), Cell::new(0, 4));
        assert_eq!(
            map,
            [".....", ".....", "##x##", "#xxx#", "#x#x#", "#xxx#", "#####"]
        );
    }

    #[test]
    fn start_next_to_goal_and_start_equal_to_goal() {
        let rows = ["...", "...", "..."];
        let map = useful_map(&rows, Cell::new(1, 1), Cell::new(1, 2));
        assert!(map.iter().all(|r| !r.contains('x')), "{map:?}");
        let g = grid(&rows);
        let u = on_simple_paths(&neighbour_table(&g), 4, 4);
        assert_eq!(u.iter().filter(|b| **b).count(), 1);
    }
}
