//! Void (NODATA) handling: every void gets a finite height from its nearest valid neighbours, taking the
//! highest of them so that clearance computed over a filled cell is never less than over its
//! surroundings. Whether a void also becomes an obstacle is the loader's [`VoidPolicy`].

use serde::{Deserialize, Serialize};

use crate::terrain::raster::Raster;
use crate::terrain::TerrainError;

/// What a void cell of the source becomes.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub(crate) enum VoidPolicy {
    /// An obstacle: the planner keeps out of terrain nobody measured. Its height is still filled
    /// (as for `fill`) so that every height in the grid is a plausible elevation.
    #[default]
    Obstacle,
    /// A free cell whose height is the highest of its nearest valid neighbours.
    Fill,
}

/// Fills every void (NaN) of `raster` in place, wave by wave from the valid cells: a void next to
/// (8-neighbourhood) cells known before this wave takes the highest of them. Returns the void mask as it
/// was (row-major, `true` = was a void). `file` names the source when everything is void.
pub(crate) fn fill_voids(raster: &mut Raster, file: &str) -> Result<Vec<bool>, TerrainError> {
    let (rows, cols) = (raster.rows, raster.cols);
    let h = &mut raster.heights_m;
    let was_void: Vec<bool> = h.iter().map(|v| v.is_nan()).collect();
    if !was_void.iter().any(|v| *v) {
        return Ok(was_void);
    }
    if was_void.iter().all(|v| *v) {
        return Err(TerrainError::AllVoid {
            file: file.to_string(),
        });
    }
    let neighbours = |i: usize| {
        let (r, c) = ((i / cols) as isize, (i % cols) as isize);
        (-1isize..=1)
            .flat_map(move |dr| (-1isize..=1).map(move |dc| (r + dr, c + dc)))
            .filter(move |&(rr, cc)| {
                (rr, cc) != (r, c) && rr >= 0 && cc >= 0 && rr < rows as isize && cc < cols as isize
            })
            .map(move |(rr, cc)| rr as usize * cols + cc as usize)
    };
    // The first wave: voids touching a valid cell.
    let mut queued = vec![false; h.len()];
    let mut wave: Vec<usize> = Vec::new();
    for i in 0..h.len() {
        if was_void[i] && neighbours(i).any(|j| !h[j].is_nan()) {
            wave.push(i);
            queued[i] = true;
        }
    }
    let mut values = Vec::new();
    while !wave.is_empty() {
        // Values from cells known before this wave only, so the order within a wave does not matter.
        values.clear();
        values.extend(wave.iter().map(|&i| {
            neighbours(i)
                .map(|j| h[j])
                .filter(|v| !v.is_nan())
                .fold(f64::NEG_INFINITY, f64::max)
        }));
        for (&i, &v) in wave.iter().zip(&values) {
            h[i] = v;
        }
        let mut next = Vec::new();
        for &i in &wave {
            for j in neighbours(i) {
                if h[j].is_nan() && !queued[j] {
                    queued[j] = true;
                    next.push(j);
                }
            }
        }
        wave = next;
    }
    Ok(was_void)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fills_from_the_highest_nearest_neighbour() {
        let n = f64::NAN;
        let mut r = Raster::new(
            "t",
            3,
            4,
            vec![10.0, n, n, n, 20.0, 5.0, n, n, 1.0, 1.0, 1.0, n],
            None,
        )
        .unwrap();
        let mask = fill_voids(&mut r, "t").unwrap();
        assert_eq!(mask.iter().filter(|m| **m).count(), 6);
        // (0,1) touches 10, 20, 5 → 20; (1,2) touches 5, 1, 1 → 5 (first wave: known neighbours only).
        assert_eq!(r.get(0, 1), Some(20.0));
        assert_eq!(r.get(1, 2), Some(5.0));
        assert_eq!(r.get(2, 3), Some(1.0));
        // (0,2) touched 5 in the first wave; (0,3) and (1,3) fill in the next waves from the filled ones.
        assert_eq!(r.get(0, 2), Some(5.0));
        assert!(r.heights_m.iter().all(|v| v.is_finite()));
    }

    #[test]
    fn all_void_is_an_error() {
        let mut r = Raster::new("t", 1, 2, vec![f64::NAN; 2], None).unwrap();
        assert!(matches!(
            fill_voids(&mut r, "t"),
            Err(TerrainError::AllVoid { .. })
        ));
    }
}
