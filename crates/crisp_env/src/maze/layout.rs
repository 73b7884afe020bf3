//! Four-room maze layouts on an 11x11 grid, generated from a layout index.
//!
//! As in the paper's appendix ("Maze navigation task") and the authors' code (paper-settings.md):
//! the border is wall; one horizontal wall at a random row in `3..=7` and one vertical wall at
//! a random column in `4..=7` split the table into four rooms; each wall has two gates, one on
//! each side of the crossing, at random positions. The start is cell (row 1, column 3), the goal
//! a random free room cell other than the start.

use std::collections::VecDeque;

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use crate::Split;

/// Cells per side of the grid.
pub const GRID: usize = 11;
/// Rows the horizontal wall may take (inclusive range of paper-settings.md).
pub const WALL_ROWS: std::ops::RangeInclusive<usize> = 3..=7;
/// Columns the vertical wall may take.
pub const WALL_COLS: std::ops::RangeInclusive<usize> = 4..=7;
/// The start cell `(row, col)`.
pub const START_CELL: (usize, usize) = (1, 3);

/// A maze layout: the wall grid, the gates, and the start and goal cells of its episode.
#[derive(Clone, Debug, PartialEq, Eq, Hash)]
pub struct MazeLayout {
    /// `walls[row][col]` is `true` for a wall cell. Row is the y index, column the x index.
    pub walls: [[bool; GRID]; GRID],
    /// Row of the horizontal inner wall.
    pub wall_row: usize,
    /// Column of the vertical inner wall.
    pub wall_col: usize,
    /// The gate cells `(row, col)`: two in the horizontal wall, then two in the vertical one.
    pub gates: [(usize, usize); 4],
    /// Start cell `(row, col)`.
    pub start: (usize, usize),
    /// Goal cell `(row, col)`.
    pub goal: (usize, usize),
}

impl MazeLayout {
    /// The layout of index `index` (0..100 train, 100..200 test, 200..300 validation; any
    /// index works). Deterministic: the same index always gives the same layout.
    pub fn generate(index: u64) -> Self {
        // A fixed salt keeps layout streams apart from other seeded streams of the project.
        let mut rng = ChaCha8Rng::seed_from_u64(index ^ 0x6d61_7a65_5f6c_6179);
        // Each split only accepts layouts whose fingerprint falls in its own class, so no
        // (layout, start, goal) can ever be shared between train, test and validation.
        // About three candidates are drawn on average.
        let class = Split::class_of(index);
        let mut layout = Self::sample(&mut rng);
        for _ in 0..256 {
            if layout.fingerprint() % 3 == class {
                break;
            }
            layout = Self::sample(&mut rng);
        }
        layout
    }

    fn sample(rng: &mut ChaCha8Rng) -> Self {
        let wall_row = rng.random_range(WALL_ROWS);
        let wall_col = rng.random_range(WALL_COLS);
        let mut walls = [[false; GRID]; GRID];
        for i in 0..GRID {
            walls[0][i] = true;
            walls[GRID - 1][i] = true;
            walls[i][0] = true;
            walls[i][GRID - 1] = true;
            walls[wall_row][i] = true;
            walls[i][wall_col] = true;
        }
        let gates = [
            (wall_row, rng.random_range(1..wall_col)),
            (wall_row, rng.random_range(wall_col + 1..GRID - 1)),
            (rng.random_range(1..wall_row), wall_col),
            (rng.random_range(wall_row + 1..GRID - 1), wall_col),
        ];
        for &(r, c) in &gates {
            walls[r][c] = false;
        }
        let start = START_CELL;
        let rooms = room_cells(wall_row, wall_col, start);
        let goal = rooms[rng.random_range(0..rooms.len())];
        Self { walls, wall_row, wall_col, gates, start, goal }
    }

    /// Layout `index` with its goal redrawn by `goal_seed`: the same walls, gates and start,
    /// the goal another random room cell (the paper's "final goals are randomly generated" on
    /// its 100 training mazes). As in [`MazeLayout::generate`], only a goal that keeps the
    /// instance's fingerprint in its split's class is taken, so a redrawn training instance is
    /// never a test or validation one. Deterministic in `(index, goal_seed)`.
    pub fn with_redrawn_goal(index: u64, goal_seed: u64) -> Self {
        let mut layout = Self::generate(index);
        let class = Split::class_of(index);
        let salt = 0x676f_616c_5f72_6564 ^ index.rotate_left(32);
        let mut rng = ChaCha8Rng::seed_from_u64(goal_seed ^ salt);
        let rooms = room_cells(layout.wall_row, layout.wall_col, layout.start);
        let own = layout.goal;
        for _ in 0..256 {
            layout.goal = rooms[rng.random_range(0..rooms.len())];
            if layout.fingerprint() % 3 == class {
                return layout;
            }
        }
        layout.goal = own;
        layout
    }

    /// A stable hash (FNV-1a) of the walls, start and goal: equal layouts have equal
    /// fingerprints on every platform and build.
    pub fn fingerprint(&self) -> u64 {
        let mut h: u64 = 0xcbf2_9ce4_8422_2325;
        let mut eat = |b: u8| {
            h ^= u64::from(b);
            h = h.wrapping_mul(0x0100_0000_01b3);
        };
        self.walls.iter().flatten().for_each(|&w| eat(u8::from(w)));
        for (r, c) in [self.start, self.goal] {
            eat(r as u8);
            eat(c as u8);
        }
        h
    }

    /// Rebuilds a layout from a wall grid alone (as found in an observation vector). Gates
    /// are recovered from the grid; start and goal are left at the start cell, to be set by
    /// the caller. Returns `None` unless the grid has closed borders and is a four-room maze.
    pub fn from_walls(walls: [[bool; GRID]; GRID]) -> Option<Self> {
        let border_closed = (0..GRID).all(|i| walls[0][i] && walls[GRID - 1][i] && walls[i][0] && walls[i][GRID - 1]);
        if !border_closed {
            return None;
        }
        // The inner walls are the row and column that are wall in all but their gates.
        let inner_row = (1..GRID - 1).find(|&r| (1..GRID - 1).filter(|&c| walls[r][c]).count() == GRID - 4)?;
        let inner_col = (1..GRID - 1).find(|&c| (1..GRID - 1).filter(|&r| walls[r][c]).count() == GRID - 4)?;
        let row_gates: Vec<_> = (1..GRID - 1).filter(|&c| !walls[inner_row][c]).collect();
        let col_gates: Vec<_> = (1..GRID - 1).filter(|&r| !walls[r][inner_col]).collect();
        if row_gates.len() != 2 || col_gates.len() != 2 {
            return None;
        }
        // Only the two inner walls may be wall inside the border.
        let clean = (1..GRID - 1).all(|r| (1..GRID - 1).all(|c| !walls[r][c] || r == inner_row || c == inner_col));
        if !clean {
            return None;
        }
        Some(Self {
            walls,
            wall_row: inner_row,
            wall_col: inner_col,
            gates: [(inner_row, row_gates[0]), (inner_row, row_gates[1]), (col_gates[0], inner_col), (col_gates[1], inner_col)],
            start: START_CELL,
            goal: START_CELL,
        })
    }

    /// Whether `(row, col)` is a wall cell (cells outside the grid count as wall).
    pub fn is_wall(&self, row: usize, col: usize) -> bool {
        row >= GRID || col >= GRID || self.walls[row][col]
    }

    /// All free cells.
    pub fn free_cells(&self) -> Vec<(usize, usize)> {
        (0..GRID).flat_map(|r| (0..GRID).map(move |c| (r, c))).filter(|&(r, c)| !self.walls[r][c]).collect()
    }

    /// The free cells reachable from `from` through 4-connected free cells (breadth first).
    pub fn reachable_from(&self, from: (usize, usize)) -> Vec<(usize, usize)> {
        let mut seen = [[false; GRID]; GRID];
        let mut queue = VecDeque::from([from]);
        let mut out = Vec::new();
        if self.is_wall(from.0, from.1) {
            return out;
        }
        seen[from.0][from.1] = true;
        while let Some((r, c)) = queue.pop_front() {
            out.push((r, c));
            let neighbours = [(r.wrapping_sub(1), c), (r + 1, c), (r, c.wrapping_sub(1)), (r, c + 1)];
            for (nr, nc) in neighbours {
                if !self.is_wall(nr, nc) && !seen[nr][nc] {
                    seen[nr][nc] = true;
                    queue.push_back((nr, nc));
                }
            }
        }
        out
    }

    /// The wall grid flattened row-major as 0/1 values (121 values of the observation).
    pub fn wall_vector(&self) -> Vec<f32> {
        self.walls.iter().flatten().map(|&w| if w { 1.0 } else { 0.0 }).collect()
    }

    /// The wall cells grouped into axis-aligned boxes `(row0, col0, row1, col1)` (inclusive):
    /// maximal horizontal and vertical runs, so that a gripper sliding along a wall meets
    /// one flat face instead of the internal edges of many cubes. Runs overlap at corners;
    /// that is harmless for static colliders.
    pub fn wall_boxes(&self) -> Vec<(usize, usize, usize, usize)> {
        let mut boxes = Vec::new();
        let mut covered = [[false; GRID]; GRID];
        for r in 0..GRID {
            let mut c = 0;
            while c < GRID {
                if self.walls[r][c] {
                    let c0 = c;
                    while c + 1 < GRID && self.walls[r][c + 1] {
                        c += 1;
                    }
                    if c > c0 {
                        boxes.push((r, c0, r, c));
                        (c0..=c).for_each(|k| covered[r][k] = true);
                    }
                }
                c += 1;
            }
        }
        for c in 0..GRID {
            let mut r = 0;
            while r < GRID {
                if self.walls[r][c] {
                    let r0 = r;
                    while r + 1 < GRID && self.walls[r + 1][c] {
                        r += 1;
                    }
                    if r > r0 || !covered[r0][c] {
                        boxes.push((r0, c, r, c));
                    }
                }
                r += 1;
            }
        }
        boxes
    }
}

/// The room cells (neither border nor inner wall nor gate) other than `start`: where a goal
/// may lie.
fn room_cells(wall_row: usize, wall_col: usize, start: (usize, usize)) -> Vec<(usize, usize)> {
    (1..GRID - 1).flat_map(|r| (1..GRID - 1).map(move |c| (r, c))).filter(|&(r, c)| r != wall_row && c != wall_col && (r, c) != start).collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::collections::{HashMap, HashSet};

    #[test]
    fn walls_and_gates_follow_the_reference_ranges() {
        for index in 0..300 {
            let l = MazeLayout::generate(index);
            assert!(WALL_ROWS.contains(&l.wall_row), "layout {index}");
            assert!(WALL_COLS.contains(&l.wall_col), "layout {index}");
            // Border closed.
            for i in 0..GRID {
                assert!(l.walls[0][i] && l.walls[GRID - 1][i] && l.walls[i][0] && l.walls[i][GRID - 1]);
            }
            // Exactly two gates per inner wall, one on each side of the crossing.
            let row_gates: Vec<_> = (1..GRID - 1).filter(|&c| !l.walls[l.wall_row][c]).collect();
            let col_gates: Vec<_> = (1..GRID - 1).filter(|&r| !l.walls[r][l.wall_col]).collect();
            assert_eq!(row_gates.len(), 2, "layout {index}");
            assert_eq!(col_gates.len(), 2, "layout {index}");
            assert!(row_gates[0] < l.wall_col && row_gates[1] > l.wall_col);
            assert!(col_gates[0] < l.wall_row && col_gates[1] > l.wall_row);
            assert!(l.walls[l.wall_row][l.wall_col], "the crossing is wall");
            // Start and goal are free and distinct.
            assert!(!l.is_wall(l.start.0, l.start.1));
            assert!(!l.is_wall(l.goal.0, l.goal.1));
            assert_ne!(l.start, l.goal);
            // 81 interior cells minus the two inner walls (17 cells) plus 4 gates.
            assert_eq!(l.free_cells().len(), 81 - 17 + 4);
        }
    }

    #[test]
    fn every_free_cell_is_reachable_in_every_layout() {
        for index in 0..300 {
            let l = MazeLayout::generate(index);
            let reach: HashSet<_> = l.reachable_from(l.start).into_iter().collect();
            let free: HashSet<_> = l.free_cells().into_iter().collect();
            assert_eq!(reach, free, "layout {index} has unreachable free cells");
        }
    }

    #[test]
    fn generation_is_deterministic_and_varied() {
        assert_eq!(MazeLayout::generate(7), MazeLayout::generate(7));
        let distinct: HashSet<_> = (0..100).map(|i| MazeLayout::generate(i).walls).collect();
        assert!(distinct.len() > 50, "only {} distinct wall grids", distinct.len());
    }

    #[test]
    fn no_layout_start_goal_is_shared_between_splits() {
        let mut owner: HashMap<MazeLayout, Split> = HashMap::new();
        for split in Split::ALL {
            for index in split.range() {
                let l = MazeLayout::generate(index);
                if let Some(other) = owner.insert(l, split) {
                    assert_eq!(other, split, "layout {index} repeats a {other:?} instance");
                }
            }
        }
    }

    #[test]
    fn redrawn_goals_keep_the_walls_vary_the_goal_and_stay_in_their_split() {
        let mut owner: HashMap<MazeLayout, Split> = HashMap::new();
        for split in [Split::Test, Split::Validation] {
            for index in split.range() {
                owner.insert(MazeLayout::generate(index), split);
            }
        }
        for index in Split::Train.range() {
            let own = MazeLayout::generate(index);
            let mut goals = HashSet::new();
            for goal_seed in 0..20 {
                let l = MazeLayout::with_redrawn_goal(index, goal_seed);
                assert_eq!(l, MazeLayout::with_redrawn_goal(index, goal_seed), "deterministic");
                assert_eq!((l.walls, l.gates, l.start), (own.walls, own.gates, own.start));
                assert!(!l.is_wall(l.goal.0, l.goal.1) && l.goal != l.start);
                assert_eq!(l.fingerprint() % 3, 0, "layout {index} left the training class");
                assert!(!owner.contains_key(&l), "layout {index} goal seed {goal_seed} is a held-out instance");
                goals.insert(l.goal);
            }
            assert!(goals.len() >= 5, "layout {index}: only {} distinct goals in 20 draws", goals.len());
        }
    }

    #[test]
    fn training_instances_beyond_the_first_100_stay_in_the_training_split() {
        let idx: Vec<u64> = (0..1000).map(|k| Split::Train.instance(k)).collect();
        assert_eq!(idx[..100], (0..100).collect::<Vec<_>>()[..], "the paper's 100 first");
        assert_eq!((idx[100], idx[199], idx[200]), (300, 399, 600));
        assert_eq!((Split::Test.instance(0), Split::Test.instance(100), Split::Validation.instance(150)), (100, 400, 550));
        let distinct: HashSet<_> = idx.iter().collect();
        assert_eq!(distinct.len(), 1000);
        let held_out: HashSet<MazeLayout> = Split::Test.range().chain(Split::Validation.range()).map(MazeLayout::generate).collect();
        for &i in &idx {
            assert_eq!(Split::class_of(i), 0, "index {i} is outside the training class");
            let l = MazeLayout::generate(i);
            assert_eq!(l.fingerprint() % 3, 0, "layout {i}");
            assert!(!held_out.contains(&l), "training instance {i} is a held-out layout");
        }
    }

    #[test]
    fn from_walls_recovers_generated_layouts() {
        for index in 0..50 {
            let l = MazeLayout::generate(index);
            let back = MazeLayout::from_walls(l.walls).expect("a generated grid parses");
            assert_eq!((back.wall_row, back.wall_col, back.gates), (l.wall_row, l.wall_col, l.gates));
        }
        let mut open = MazeLayout::generate(0).walls;
        open[0][5] = false;
        assert!(MazeLayout::from_walls(open).is_none(), "an open border is rejected");
        let mut extra = MazeLayout::generate(0).walls;
        extra[1][1] = true;
        assert!(MazeLayout::from_walls(extra).is_none(), "a stray wall cell is rejected");
    }

    #[test]
    fn wall_boxes_cover_exactly_the_wall_cells() {
        for index in 0..50 {
            let l = MazeLayout::generate(index);
            let mut covered = [[false; GRID]; GRID];
            for (r0, c0, r1, c1) in l.wall_boxes() {
                for row in covered.iter_mut().take(r1 + 1).skip(r0) {
                    for cell in row.iter_mut().take(c1 + 1).skip(c0) {
                        *cell = true;
                    }
                }
            }
            assert_eq!(covered, l.walls, "layout {index}");
        }
    }
}
