//! One ant's walk, Step 3 of Section 5.1: from the start it moves by Eq. (6) until it stands on the
//! goal, never onto a cell of its tabu list, and steps back out of dead ends.
//!
//! This is the planner's hot loop, shaped for it: the weights of Eq. (6) come ready per cell
//! ([`Ready`], refreshed by the colony once per iteration); the tabu list is a byte of open moves per
//! cell, closed when a neighbour is entered, on a grid padded by one cell so that neighbours are
//! index arithmetic ([`Frame`]); tabu moves are masked rather than branched on. Each step waits on
//! the one before (weights, sum, draw, compare), so the colony walks two ants at once, interleaved
//! ([`Lane`]), to give the processor independent work.

use rand::Rng;

use crate::planner::colony::Walk;
use crate::planner::moves::Direction;
use crate::planner::transition::roulette_masked;

/// One cell's weights of Eq. (6), τ^α·η^β·μ, for a move that turns (or leaves the start) and for
/// one that keeps the previous direction; 0 when infeasible. Side by side: a step reads one block.
#[derive(Debug, Clone, Copy, Default)]
pub(crate) struct Ready {
    /// Weight of each move when it turns (on the start cell: with no heading).
    pub(crate) turn: [f64; 8],
    /// Weight of each move when it keeps the previous direction.
    pub(crate) straight: [f64; 8],
}

/// Index arithmetic for the walk: a step in direction k adds `cell[k]` to a cell index and `padded[k]`
/// to its index on the grid padded by one cell all round, so that every neighbour of a real cell has
/// a slot.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Frame {
    cols: usize,
    cell: [usize; 8],
    padded: [usize; 8],
}

impl Frame {
    /// The frame of a grid `cols` cells wide.
    pub(crate) fn new(cols: usize) -> Self {
        let off = |width: usize| {
            Direction::ALL.map(|d| {
                let (dr, dc) = d.offset();
                (dr * width as isize + dc) as usize
            })
        };
        Self {
            cols,
            cell: off(cols),
            padded: off(cols + 2),
        }
    }

    /// The padded index of cell index `i`.
    pub(crate) fn pad(&self, i: usize) -> usize {
        (i / self.cols + 1) * (self.cols + 2) + i % self.cols + 1
    }

    /// Cells of the padded grid of `rows` rows.
    pub(crate) fn padded_len(&self, rows: usize) -> usize {
        (rows + 2) * (self.cols + 2)
    }
}

/// `LANES[m][k]` is all ones when bit k of `m` is set, else 0: a byte of move flags as lane masks.
static LANES: [[u64; 8]; 256] = {
    let mut t = [[0u64; 8]; 256];
    let mut m = 0;
    while m < 256 {
        let mut k = 0;
        while k < 8 {
            if m >> k & 1 == 1 {
                t[m][k] = u64::MAX;
            }
            k += 1;
        }
        m += 1;
    }
    t
};

/// What every ant reads: the colony's tables for the walk, refreshed between iterations.
#[derive(Debug, Clone)]
pub(crate) struct Tables {
    /// The start's cell index.
    pub(crate) start: usize,
    /// The goal's cell index.
    pub(crate) goal: usize,
    /// Per cell: the direction of a move onto the goal when μ is infinite there (Eq. 5), else 8.
    pub(crate) goal_dir: Vec<u8>,
    /// Per cell: the weights of Eq. (6).
    pub(crate) ready: Vec<Ready>,
    /// Per padded cell: bit k set when move k is feasible.
    pub(crate) feasible: Vec<u8>,
    /// The grid's index arithmetic.
    pub(crate) frame: Frame,
}

/// Where an ant stands: its cell index, its padded index and its heading (bit k set when the last
/// step went in direction k; 0 at the start). Kept by value, so that it lives in registers.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Pos {
    cur: usize,
    pc: usize,
    heading: usize,
}

/// One ant's buffers, reused from ant to ant: its walk and its tabu list.
#[derive(Debug, Clone, Default)]
pub(crate) struct Lane {
    /// The walk so far.
    pub(crate) walk: Walk,
    /// Per padded cell: bit k set when move k is feasible and leads to a cell not yet visited.
    open: Vec<u8>,
}

impl Tables {
    /// Puts a new ant on the start of `lane`: an empty walk, every cell but the start open.
    pub(crate) fn launch(&self, lane: &mut Lane) -> Pos {
        let walk = &mut lane.walk;
        walk.path.clear();
        walk.dirs.clear();
        walk.dead_ends = 0;
        lane.open.clear();
        lane.open.extend_from_slice(&self.feasible);
        let pc = self.frame.pad(self.start);
        self.enter(&mut lane.open, pc);
        walk.path.push(self.start as u32);
        Pos {
            cur: self.start,
            pc,
            heading: 0,
        }
    }

    /// Entering a cell closes the moves onto it from each of its neighbours (moves are symmetric, an
    /// infeasible one is closed already, and the padding absorbs the grid's edge): in the rows
    /// above, beside and below, the bit of the move back, the opposite direction.
    #[inline(always)]
    fn enter(&self, open: &mut [u8], pc: usize) {
        let width = self.frame.cols + 2;
        let above = &mut open[pc - width - 1..][..3];
        above[0] &= !(1 << 4);
        above[1] &= !(1 << 5);
        above[2] &= !(1 << 6);
        let beside = &mut open[pc - 1..][..3];
        beside[0] &= !(1 << 3);
        beside[2] &= !(1 << 7);
        let below = &mut open[pc + width - 1..][..3];
        below[0] &= !(1 << 2);
        below[1] &= !(1 << 1);
        below[2] &= !(1 << 0);
    }

    /// One move by Eq. (6), or one step back out of a dead end (the dead end stays tabu). Returns
    /// false, moving nothing, once the ant stands on the goal.
    #[inline(always)]
    pub(crate) fn step<R: Rng + ?Sized>(
        &self,
        pos: &mut Pos,
        lane: &mut Lane,
        rng: &mut R,
    ) -> bool {
        let Pos { cur, pc, heading } = *pos;
        if cur == self.goal {
            return false;
        }
        let (frame, walk) = (&self.frame, &mut lane.walk);
        let k = if self.goal_dir[cur] < 8 {
            // μ is infinite on the goal (Eq. 5): it takes all the probability.
            self.goal_dir[cur] as usize
        } else {
            let free = lane.open[pc];
            if free == 0 {
                walk.dead_ends += 1;
                walk.path.pop();
                let Some(came) = walk.dirs.pop() else {
                    // Only when the goal is walled off, which the caller rules out first.
                    debug_assert!(false, "an ant backtracked past the start: goal unreachable");
                    return false;
                };
                *pos = Pos {
                    cur: cur.wrapping_sub(frame.cell[came.index()]),
                    pc: pc.wrapping_sub(frame.padded[came.index()]),
                    heading: walk.dirs.last().map_or(0, |d| 1 << d.index()),
                };
                return true;
            }
            if free.is_power_of_two() {
                // One open move: Eq. (6) gives it probability 1 (or, for a weight of 0, the uniform
                // fallback does), so nothing is drawn. About a sixth of the steps.
                free.trailing_zeros() as usize
            } else {
                // Lane masks select the straight move's weight and zero the tabu ones: vector ands
                // rather than branches on the (random) neighbourhood.
                let (r, straight, open) =
                    (&self.ready[cur], &LANES[heading], &LANES[usize::from(free)]);
                let w: [f64; 8] = std::array::from_fn(|k| {
                    let bits = (r.turn[k].to_bits() & !straight[k])
                        | (r.straight[k].to_bits() & straight[k]);
                    f64::from_bits(bits & open[k])
                });
                roulette_masked(&w, u32::from(free), rng)
            }
        };
        let next = Pos {
            cur: cur.wrapping_add(frame.cell[k]),
            pc: pc.wrapping_add(frame.padded[k]),
            heading: 1 << k,
        };
        self.enter(&mut lane.open, next.pc);
        walk.path.push(next.cur as u32);
        walk.dirs.push(Direction::ALL[k]);
        *pos = next;
        true
    }
}

#[cfg(test)]
mod tests {
    use rand::{RngCore, SeedableRng};
    use rand_pcg::Pcg64Mcg;

    use crate::planner::colony::{Colony, Distances, Features, Walk};
    use crate::planner::moves::is_valid_path;
    use crate::planner::PlannerConfig;
    use crate::terrain::{Cell, Grid};

    /// An RNG that counts its draws.
    struct Counting(Pcg64Mcg, usize);

    impl RngCore for Counting {
        fn next_u32(&mut self) -> u32 {
            self.1 += 1;
            self.0.next_u32()
        }
        fn next_u64(&mut self) -> u64 {
            self.1 += 1;
            self.0.next_u64()
        }
        fn fill_bytes(&mut self, dst: &mut [u8]) {
            self.1 += 1;
            self.0.fill_bytes(dst)
        }
    }

    fn cells(grid: &Grid, walk: &Walk) -> Vec<Cell> {
        walk.path
            .iter()
            .map(|i| grid.cell_at(*i as usize))
            .collect()
    }

    #[test]
    fn a_corridor_needs_no_draw() {
        // One row: every move but the first is forced (the cell behind is tabu).
        let grid = Grid::flat(1, 8);
        let cfg = PlannerConfig::default();
        let (start, goal) = (Cell::new(0, 0), Cell::new(0, 7));
        let d = Distances::euclidean(&grid, start, goal);
        let colony = Colony::new(&grid, start, goal, &cfg, Features::BASELINE, &d);
        let mut rng = Counting(Pcg64Mcg::seed_from_u64(1), 0);
        let mut walk = Walk::default();
        colony.walk(&mut rng, &mut walk);
        assert_eq!(
            cells(&grid, &walk),
            (0..8).map(|c| Cell::new(0, c)).collect::<Vec<_>>()
        );
        assert_eq!((rng.1, walk.dead_ends), (0, 0));
    }

    #[test]
    fn a_dead_end_is_stepped_out_of_and_counted() {
        // A pocket open towards the start: row 1 is a wall but for (1, 0); the goal is below it.
        //   S . . . .
        //   . # # # #
        //   . . . . G
        let mut grid = Grid::flat(3, 5);
        for c in 1..5 {
            grid.set_blocked(Cell::new(1, c), true);
        }
        let cfg = PlannerConfig::default();
        let (start, goal) = (Cell::new(0, 0), Cell::new(2, 4));
        let d = Distances::euclidean(&grid, start, goal);
        let colony = Colony::new(&grid, start, goal, &cfg, Features::IMPROVED, &d);
        let mut walk = Walk::default();
        let mut backs = 0;
        for seed in 0..40 {
            colony.walk(&mut Pcg64Mcg::seed_from_u64(seed), &mut walk);
            let path = cells(&grid, &walk);
            assert!(is_valid_path(&grid, &path), "{path:?}");
            assert_eq!((path[0], *path.last().unwrap()), (start, goal));
            assert_eq!(path.len(), walk.dirs.len() + 1);
            backs += walk.dead_ends;
        }
        // The pocket along row 0 is the greedy way towards the goal's column: some ants go in.
        assert!(backs > 0);
    }
}
