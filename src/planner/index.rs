//! Path quality: length L, height standard deviation F, turns T and the comprehensive index
//! S = X·L + Y·F + Z·T of Eq. (7).

use crate::planner::moves::{path_length_cells, Direction};
use crate::terrain::{Cell, Grid};

/// F: the (population) standard deviation of the elevations of the cells walked, metres.
pub(crate) fn height_sd_m(grid: &Grid, path: &[Cell]) -> f64 {
    if path.is_empty() {
        return 0.0;
    }
    let n = path.len() as f64;
    let mean = path.iter().map(|c| grid.height_m(*c)).sum::<f64>() / n;
    let var = path
        .iter()
        .map(|c| (grid.height_m(*c) - mean).powi(2))
        .sum::<f64>()
        / n;
    var.sqrt()
}

/// T: the number of direction changes between consecutive steps.
pub(crate) fn turns(path: &[Cell]) -> usize {
    let dirs: Vec<Option<Direction>> = path
        .windows(2)
        .map(|w| Direction::between(w[0], w[1]))
        .collect();
    dirs.windows(2).filter(|d| d[0] != d[1]).count()
}

/// The three measures of a path and its index.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PathScore {
    /// L, length in cells.
    pub length_cells: f64,
    /// F, height standard deviation, metres.
    pub(crate) height_sd_m: f64,
    /// T, turns.
    pub turns: usize,
    /// S = X·L + Y·F + Z·T.
    pub index: f64,
}

/// Eq. (7) for a path with weights X, Y, Z.
pub fn score(grid: &Grid, path: &[Cell], x: f64, y: f64, z: f64) -> PathScore {
    let length_cells = path_length_cells(path);
    let height_sd_m = height_sd_m(grid, path);
    let turns = turns(path);
    PathScore {
        length_cells,
        height_sd_m,
        turns,
        index: x * length_cells + y * height_sd_m + z * turns as f64,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    #[test]
    fn eq7_by_hand() {
        let g = Grid::new(
            "g",
            2,
            3,
            vec![0.0, 2.0, 4.0, 6.0, 8.0, 10.0],
            vec![false; 6],
            None,
        )
        .unwrap();
        // (0,0) -> (0,1) -> (1,2): one orthogonal, one diagonal step, one turn.
        let p = [Cell::new(0, 0), Cell::new(0, 1), Cell::new(1, 2)];
        let s = score(&g, &p, 1.0, 0.1, 0.1);
        assert_relative_eq!(s.length_cells, 1.0 + 2f64.sqrt());
        // Heights 0, 2, 10: mean 4, variance (16 + 4 + 36)/3.
        assert_relative_eq!(s.height_sd_m, (56.0f64 / 3.0).sqrt());
        assert_eq!(s.turns, 1);
        assert_relative_eq!(
            s.index,
            1.0 + 2f64.sqrt() + 0.1 * (56.0f64 / 3.0).sqrt() + 0.1
        );
    }

    #[test]
    fn straight_path_has_no_turns() {
        let p: Vec<Cell> = (0..5).map(|c| Cell::new(2, c)).collect();
        assert_eq!(turns(&p), 0);
        assert_eq!(turns(&p[..1]), 0);
    }
}
