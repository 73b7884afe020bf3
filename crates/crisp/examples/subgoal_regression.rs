//! Diagnostic: can the high level's network read the maze's flat wall grid well enough to carry
//! "where the expert goes next" to mazes it has not seen? Supervised regression, no RL: the
//! question behind the maze's plateau (agents at 0.9 on their training mazes, 0.6-0.7 on
//! held-out ones) is whether the input (the gripper position, 121 wall cells, the goal) lets an
//! MLP generalize wall reading from a hundred mazes at all.
//!
//! `cargo run --release -p crisp --example subgoal_regression -- [DEMOS...] [--updates N] [--window K] [--no-grid]`
//!
//! For each count in `DEMOS` (default `100 1000 4000`) it generates that many RRT demos over as
//! many training instances (`crisp_expert::generate_over`; the paper's 100 is the first), and
//! labels every demo state `s_t` with the state `K` steps ahead (`s_{min(t+K, T)}`, default 5:
//! about 0.25 m along the expert's path; the demos are about 15 steps long). An MLP of the CPU
//! preset's shape (3x256 relu) maps the high level's input (observation and goal, normalized
//! and grid-scaled as the trainer does) to that subgoal, as an offset from the gripper, with
//! Adam (1e-3) on batches of 256 for `N` updates (default 20000). It reports, on the training
//! rows and on the rows of 100 demos on the held-out test instances 100..200 (made with the
//! same expert, used only here):
//! - the mean error of the predicted subgoal (m) and the share within 0.05 m (the task's
//!   threshold);
//! - the share of predictions whose straight line from the gripper stays clear of the walls
//!   (`wall-free`), next to the same share for the labels: a subgoal across a wall is the
//!   high level's failure the maze diagnostics found on held-out mazes.
//!
//! `--no-grid` zeroes the 121 cells: what the position and goal alone give, the floor of how
//! much the grid helps.
//!
//! `--ego R` replaces the 121 cells by an egocentric map: the `(2R + 1)^2` cells around the
//! gripper's cell (the grid shifted so that the gripper's cell is the centre, cells off the grid
//! counted as wall; R = 10 sees the whole grid from any cell), so that "a wall just east of me"
//! is the same input unit in every maze. It asks whether a gripper-centred view of the same
//! walls lets the network generalize from few mazes.
//!
//! `--conv` reads the wall cells (raw 0/1, the 11x11 grid or the `--ego` map) as an image
//! through two 3x3 convolutions (16 channels, then 32 of stride 2, relu) before the MLP: does
//! a detector of local wall patterns (a gate is a free cell in a wall line), shared over the
//! grid, carry from few mazes better than the MLP's per-cell weights? 20000 updates on the
//! 11x11 grid took 15 minutes here, sharing the two cores with another run.
use burn::module::Module;
use burn::nn::PaddingConfig2d;
use burn::nn::conv::{Conv2d, Conv2dConfig};
use burn::optim::{AdamConfig, GradientsParams};
use burn::tensor::Tensor;
use crisp_env::maze::MazeEnv;
use crisp_env::{Env, TaskKind};
use crisp_expert::Episode;
use crisp_learn::nn::{Activation, Mlp};
use crisp_learn::normalizer::{Normalizer, NormalizerConfig};
use crisp_learn::{matrix, train_device, values};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

const GRID_SCALE: f32 = 0.03;

/// `--conv`: two 3x3 convolutions (16 then 32 channels, the second of stride 2) read the raw
/// wall cells as a `side x side` image; their features, the position and the goal feed the MLP.
#[derive(Module, Debug)]
struct ConvNet {
    c1: Conv2d,
    c2: Conv2d,
    mlp: Mlp,
    #[module(skip)]
    side: usize,
}

impl ConvNet {
    fn new(d_in: usize, side: usize, rng: &mut ChaCha8Rng, device: &burn::tensor::Device) -> Self {
        let c1 = Conv2dConfig::new([1, 16], [3, 3]).with_padding(PaddingConfig2d::Same).init(device);
        let c2 = Conv2dConfig::new([16, 32], [3, 3]).with_stride([2, 2]).with_padding(PaddingConfig2d::Explicit(1, 1, 1, 1)).init(device);
        let out = side.div_ceil(2);
        let mlp = Mlp::new(32 * out * out + d_in - side * side, &[256, 256, 256], 3, Activation::Relu, rng, device);
        Self { c1, c2, mlp, side }
    }

    fn forward(&self, x: Tensor<2>) -> Tensor<2> {
        let [n, d] = x.dims();
        let cells = self.side * self.side;
        let g = x.clone().slice([0..n, 3..3 + cells]).reshape([n, 1, self.side, self.side]);
        let h = burn::tensor::activation::relu(self.c1.forward(g));
        let h = burn::tensor::activation::relu(self.c2.forward(h));
        let [_, c, a, b] = h.dims();
        let h = h.reshape([n, c * a * b]);
        let rest = Tensor::cat(vec![x.clone().slice([0..n, 0..3]), x.slice([0..n, 3 + cells..d])], 1);
        self.mlp.forward(Tensor::cat(vec![h, rest], 1))
    }
}

/// The regression's network: the plain MLP or [`ConvNet`].
enum Net {
    Mlp(Mlp),
    Conv(Box<ConvNet>),
}

impl Net {
    fn forward(&self, x: Tensor<2>) -> Tensor<2> {
        match self {
            Net::Mlp(m) => m.forward(x),
            Net::Conv(c) => c.forward(x),
        }
    }
}

/// Regression rows: inputs (observation and goal), the gripper position, the label, the layout.
#[derive(Default)]
struct Rows {
    x: Vec<Vec<f32>>,
    pos: Vec<[f32; 2]>,
    label: Vec<[f32; 3]>,
    layout: Vec<u64>,
}

fn rows(demos: &[Episode], window: usize, no_grid: bool, ego: Option<usize>) -> Rows {
    let mut r = Rows::default();
    for e in demos {
        let t_end = e.actions.len();
        for t in 0..t_end {
            let mut x = match ego {
                Some(radius) => crisp_env::maze::egocentric_map(&e.observations[t], radius),
                None => e.observations[t].clone(),
            };
            if no_grid {
                for v in &mut x[3..] {
                    *v = 0.0;
                }
            }
            x.extend_from_slice(&e.desired_goals[t]);
            let a = &e.achieved_goals[(t + window).min(t_end)];
            r.x.push(x);
            r.pos.push([e.observations[t][0], e.observations[t][1]]);
            r.label.push([a[0], a[1], a[2]]);
            r.layout.push(e.layout);
        }
    }
    r
}

/// 100 expert demos on the test instances 100..200 (one per layout that the expert solves).
fn held_out_demos() -> Vec<Episode> {
    let mut env = MazeEnv::new();
    let config = crisp_expert::maze::MazeExpertConfig::default();
    (100..200)
        .filter_map(|layout| {
            let mut rng = ChaCha8Rng::seed_from_u64(layout);
            crisp_expert::maze::demo(&mut env, layout, &config, &mut rng).ok().map(|(e, _)| e)
        })
        .collect()
}

struct Report {
    error: f32,
    within: f32,
    wall_free: f32,
    label_wall_free: f32,
}

/// The rows' inputs normalized as the trainer does, row-major.
fn normalized(norm: &Normalizer, rows: &Rows, raw_cells: Option<usize>) -> Vec<f32> {
    let mut flat = Vec::with_capacity(rows.x.len() * norm.dim());
    for x in &rows.x {
        let mut v = x.clone();
        norm.normalize(&mut v);
        if let Some(cells) = raw_cells {
            v[3..3 + cells].copy_from_slice(&x[3..3 + cells]);
        }
        flat.extend(v);
    }
    flat
}

/// Scores `net` on `rows`, whose normalized inputs are `inputs`.
fn evaluate(net: &Net, inputs: &[f32], rows: &Rows, checkers: &mut std::collections::HashMap<u64, crisp_expert::rrt::CollisionChecker>) -> Report {
    let device = train_device();
    let out = values(net.forward(matrix(inputs, rows.x.len(), inputs.len() / rows.x.len(), &device)).detach());
    let (mut error, mut within, mut free, mut label_free) = (0.0, 0.0, 0.0, 0.0);
    let mut env = MazeEnv::new();
    for (i, label) in rows.label.iter().enumerate() {
        let p = rows.pos[i];
        let pred = [p[0] + out[3 * i], p[1] + out[3 * i + 1]];
        let e = ((pred[0] - label[0]).powi(2) + (pred[1] - label[1]).powi(2)).sqrt();
        error += e;
        within += f32::from(e <= 0.05);
        let checker = checkers.entry(rows.layout[i]).or_insert_with(|| {
            env.reset(rows.layout[i]);
            crisp_expert::maze::checker(&env, 0.0)
        });
        free += f32::from(checker.segment_free(p, pred));
        label_free += f32::from(checker.segment_free(p, [label[0], label[1]]));
    }
    let n = rows.label.len() as f32;
    Report { error: error / n, within: within / n, wall_free: free / n, label_wall_free: label_free / n }
}

fn main() {
    let mut counts = Vec::new();
    let (mut updates, mut window, mut no_grid, mut ego, mut conv) = (20_000usize, 5usize, false, None, false);
    let mut args = std::env::args().skip(1);
    while let Some(a) = args.next() {
        match a.as_str() {
            "--updates" => updates = args.next().and_then(|v| v.parse().ok()).expect("--updates N"),
            "--window" => window = args.next().and_then(|v| v.parse().ok()).expect("--window K"),
            "--no-grid" => no_grid = true,
            "--conv" => conv = true,
            "--ego" => ego = Some(args.next().and_then(|v| v.parse().ok()).expect("--ego RADIUS")),
            n => counts.push(n.parse::<usize>().unwrap_or_else(|_| panic!("not a demo count: {n}"))),
        }
    }
    if counts.is_empty() {
        counts = vec![100, 1000, 4000];
    }
    let held_out = rows(&held_out_demos(), window, no_grid, ego);
    let spec = TaskKind::Maze.make().spec().clone();
    println!(
        "window {window} steps, {updates} updates of 256, 3x256 relu, grid x {GRID_SCALE}{}{}{}",
        ego.map(|h| format!(", egocentric map of radius {h}")).unwrap_or_default(),
        if no_grid { ", grid zeroed" } else { "" },
        if conv { ", raw cells through 2 convolutions (16, 32 channels)" } else { "" }
    );
    println!("held-out: {} rows from demos on test instances 100..200", held_out.x.len());
    println!(
        "| training demos (instances) | rows | train error (m) | train within 0.05 | train wall-free (labels) | held-out error (m) | held-out within 0.05 | held-out wall-free (labels) |"
    );
    println!("|---|---|---|---|---|---|---|---|");
    let mut checkers = std::collections::HashMap::new();
    for count in counts {
        let demos = crisp_expert::generate_over(TaskKind::Maze, count, 0, count, &|_, _| {}).demos.episodes;
        let train = rows(&demos, window, no_grid, ego);
        let d_in = train.x[0].len();
        let mut norm = Normalizer::new(d_in, NormalizerConfig::default()).with_scale(if ego.is_some() { 3..d_in - 3 } else { spec.grid_dims.clone() }, GRID_SCALE);
        for x in &train.x {
            norm.update(x);
        }
        let side = ego.map_or(11, |r| 2 * r + 1);
        let raw_cells = conv.then_some(side * side);
        let inputs = normalized(&norm, &train, raw_cells);
        let targets: Vec<[f32; 3]> = train.label.iter().zip(&train.pos).map(|(l, p)| [l[0] - p[0], l[1] - p[1], 0.0]).collect();
        let device = train_device();
        let mut rng = ChaCha8Rng::seed_from_u64(0);
        let mut net = if conv {
            Net::Conv(Box::new(ConvNet::new(d_in, side, &mut rng, &device)))
        } else {
            Net::Mlp(Mlp::new(d_in, &[256, 256, 256], 3, Activation::Relu, &mut rng, &device))
        };
        let mut opt_mlp = AdamConfig::new().with_epsilon(1e-8).init();
        let mut opt_conv = AdamConfig::new().with_epsilon(1e-8).init();
        let batch = 256;
        for _ in 0..updates {
            let (mut xb, mut yb) = (Vec::with_capacity(batch * d_in), Vec::with_capacity(batch * 3));
            for _ in 0..batch {
                let i = rng.random_range(0..train.x.len());
                xb.extend_from_slice(&inputs[i * d_in..(i + 1) * d_in]);
                yb.extend_from_slice(&targets[i]);
            }
            let pred = net.forward(matrix(&xb, batch, d_in, &device));
            let loss = (pred - matrix(&yb, batch, 3, &device)).powf_scalar(2.0).mean();
            let grads = loss.backward();
            net = match net {
                Net::Mlp(m) => {
                    let g = GradientsParams::from_grads(grads, &m);
                    Net::Mlp(opt_mlp.step(1e-3, m, g))
                }
                Net::Conv(c) => {
                    let g = GradientsParams::from_grads(grads, &*c);
                    Net::Conv(Box::new(opt_conv.step(1e-3, *c, g)))
                }
            };
        }
        let t = evaluate(&net, &inputs, &train, &mut checkers);
        let h = evaluate(&net, &normalized(&norm, &held_out, raw_cells), &held_out, &mut checkers);
        println!(
            "| {count} | {} | {:.3} | {:.2} | {:.2} ({:.2}) | {:.3} | {:.2} | {:.2} ({:.2}) |",
            train.x.len(),
            t.error,
            t.within,
            t.wall_free,
            t.label_wall_free,
            h.error,
            h.within,
            h.wall_free,
            h.label_wall_free
        );
    }
}
