//! The methods the paper compares, as data.
//!
//! Every method is one arm of [`Method::spec`], a plain [`MethodSpec`]: how many levels it has,
//! how it turns the demos into expert data, which regularizer each level carries, whether its
//! primitive learns, and HAC's and HIER-NEG's extra transitions. The trainer reads the spec and
//! never the method's name, so a new method is one new arm of an exhaustive `match` that the
//! compiler demands. The table of every spec is in `docs/methods.md` and is checked against
//! this file by a test.

/// Which algorithm the trainer runs. All share one trainer; what each does is its
/// [`Method::spec`].
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, serde::Serialize, schemars::JsonSchema, serde::Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Method {
    /// CRISP with the LSGAN IRL regularizer at both levels, `D_g` from PIP (Algorithm 2,
    /// Eq. 1-4).
    CrispIrl,
    /// CRISP with the BC (Q-filtered) regularizer at both levels, `D_g` from PIP (Eq. 5-6).
    CrispBc,
    /// CRISP-IRL with `D_g` from fixed-window parsing.
    CrispRpl,
    /// Relay policy learning as the paper compares it: fixed-window parsing, BC regularization.
    Rpl,
    /// Two-level SAC, no demos.
    Hier,
    /// HIER with a penalty on the high level whenever the primitive misses its subgoal.
    HierNeg,
    /// RAPS as the paper sets it up for the maze: the high level (SAC) proposes subgoals and the
    /// hand-designed primitive ([`crate::primitive::StraightLine`]) travels straight toward
    /// each; nothing learns at the low level, no demos. Maze only: the paper's table-top
    /// primitives (reach, open, close) change the high level's action space and are not built.
    Raps,
    /// HAC (Hierarchical Actor-Critic, Levy et al. 2019) on two levels of SAC, no demos: the
    /// high level learns from hindsight action transitions (the subgoal it asked for replaced
    /// by what the primitive reached), hindsight goals (HER) and subgoal testing (with
    /// probability [`crate::config::BaselineSettings::subgoal_test_prob`] a subgoal is tried with the
    /// primitive acting without noise, and a miss adds a transition with the subgoal asked for,
    /// reward `-H` and no bootstrap, `H` the high level's horizon).
    Hac,
    /// SAGA (state-conditioned adversarial subgoal generation, Wang et al. 2023) on two levels
    /// of SAC, no demos: a discriminator tells the high level's subgoals from the states the
    /// current primitive reached from the same states (the newest
    /// [`crate::config::BaselineSettings::saga_recent_episodes`] high-level episodes), and the high
    /// level is pushed toward subgoals it cannot tell apart: CRISP-IRL's high-level term
    /// (Eq. 1, 3, same weights) with the primitive's own reach in place of `D_g`.
    Saga,
    /// One-level SAC over the full horizon.
    Flat,
    /// DAC (Discriminator Actor-Critic, Kostrikov et al. 2019), the paper's flat baseline
    /// with demos, in the form CRISP's regularizers take: one-level SAC over the full horizon on
    /// the sparse reward, its actor also pushed by the LSGAN discriminator of Eq. 2 (weight
    /// `psi`, Eq. 4) trained on the demos' (state, final goal, action) rows. Kostrikov's DAC
    /// feeds the discriminator to the critic as a reward instead.
    Dac,
    /// Behaviour cloning: one-level policy regressed onto the demos' (state, final goal,
    /// action) rows (squared error, no Q-filter, no RL term in the actor loss).
    Bc,
}

/// How many levels a method has.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Levels {
    /// One policy acting toward the episode's goal for the whole horizon.
    One,
    /// A high level proposing a subgoal every `c` steps and a primitive pursuing it.
    Two,
}

/// How a method turns the demos into subgoals (`D_g`).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Parsing {
    /// The demos are not parsed (no demos, or a flat method that imitates their steps).
    None,
    /// Primitive-informed parsing (Algorithm 1, the variant of [`crate::pip::PipConfig`]),
    /// redone every `pip_period` epochs with the current primitive.
    Pip,
    /// Fixed windows of [`crate::config::PipSettings::window`] demo states, parsed once.
    Window,
}

/// A level's regularizer: the term added to its actor loss from expert rows.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Regularizer {
    /// Plain SAC.
    None,
    /// The LSGAN discriminator's adversarial term (Eq. 1-4), weight `psi`, with the RL term at
    /// `rl_weight`.
    Lsgan,
    /// Q-filtered behaviour cloning (Eq. 5-6), weight `psi`, with the RL term at `rl_weight`.
    Bc,
    /// Pure regression onto the expert rows: unit weight, no Q-filter, no RL term.
    Imitation,
}

impl Regularizer {
    /// Whether the level has a regularizer at all.
    pub fn is_some(self) -> bool {
        self != Regularizer::None
    }
}

/// The low level: a learner, or the task's hand-designed primitive.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum PrimitiveKind {
    /// SAC, trained with the high level.
    Learned,
    /// The task's hand-designed primitive (only the maze has one: [`crate::primitive::StraightLine`]).
    HandMade,
}

/// Which expert rows a method's regularizers learn from.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ExpertData {
    /// None: the method uses no demos.
    None,
    /// The demos parsed into `D_g` (both levels' rows: Eq. 1's and Eq. 2's).
    Subgoals,
    /// Every demo step toward the demo's final goal (the flat methods with demos).
    DemoSteps,
    /// No demos: the states the primitive reached in the newest high-level episodes (SAGA).
    RecentReach,
}

/// What a method does, as data. The trainer reads nothing else of a method.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct MethodSpec {
    /// One level or two.
    pub levels: Levels,
    /// How the demos become `D_g`.
    pub parsing: Parsing,
    /// The high level's regularizer ([`Regularizer::None`] for a flat method).
    pub high: Regularizer,
    /// The low level's (or the flat policy's) regularizer.
    pub low: Regularizer,
    /// The low level.
    pub primitive: PrimitiveKind,
    /// The expert rows the regularizers learn from.
    pub expert_data: ExpertData,
    /// HAC's subgoal testing (`subgoal_test_prob`, a `-H` transition per tested miss).
    pub subgoal_testing: bool,
    /// HAC's hindsight actions: a missed subgoal is stored as what the primitive reached.
    pub hindsight_actions: bool,
    /// HIER-NEG's `miss_penalty` on the high level when the primitive misses.
    pub miss_penalty: bool,
}

impl MethodSpec {
    /// Whether the method is a hierarchy.
    pub fn hierarchical(&self) -> bool {
        self.levels == Levels::Two
    }

    /// Whether the method loads the demos.
    pub fn uses_demos(&self) -> bool {
        matches!(self.expert_data, ExpertData::Subgoals | ExpertData::DemoSteps)
    }
}

/// A two-level method without demos or regularizers: what HIER is, and where the other
/// hierarchies start.
const HIERARCHY: MethodSpec = MethodSpec {
    levels: Levels::Two,
    parsing: Parsing::None,
    high: Regularizer::None,
    low: Regularizer::None,
    primitive: PrimitiveKind::Learned,
    expert_data: ExpertData::None,
    subgoal_testing: false,
    hindsight_actions: false,
    miss_penalty: false,
};

/// A one-level method without demos (FLAT).
const FLAT: MethodSpec = MethodSpec { levels: Levels::One, ..HIERARCHY };

impl Method {
    /// Every method.
    pub const ALL: [Method; 12] = [
        Method::CrispIrl,
        Method::CrispBc,
        Method::CrispRpl,
        Method::Rpl,
        Method::Hier,
        Method::HierNeg,
        Method::Hac,
        Method::Saga,
        Method::Raps,
        Method::Flat,
        Method::Dac,
        Method::Bc,
    ];

    /// What the method does.
    pub const fn spec(self) -> MethodSpec {
        /// A hierarchy regularized at both levels by the same term from the parsed demos.
        const fn parsed(parsing: Parsing, regularizer: Regularizer) -> MethodSpec {
            MethodSpec { parsing, high: regularizer, low: regularizer, expert_data: ExpertData::Subgoals, ..HIERARCHY }
        }
        match self {
            Method::CrispIrl => parsed(Parsing::Pip, Regularizer::Lsgan),
            Method::CrispBc => parsed(Parsing::Pip, Regularizer::Bc),
            Method::CrispRpl => parsed(Parsing::Window, Regularizer::Lsgan),
            Method::Rpl => parsed(Parsing::Window, Regularizer::Bc),
            Method::Hier => HIERARCHY,
            Method::HierNeg => MethodSpec { miss_penalty: true, ..HIERARCHY },
            Method::Hac => MethodSpec { subgoal_testing: true, hindsight_actions: true, ..HIERARCHY },
            Method::Saga => MethodSpec { high: Regularizer::Lsgan, expert_data: ExpertData::RecentReach, ..HIERARCHY },
            Method::Raps => MethodSpec { primitive: PrimitiveKind::HandMade, ..HIERARCHY },
            Method::Flat => FLAT,
            Method::Dac => MethodSpec { low: Regularizer::Lsgan, expert_data: ExpertData::DemoSteps, ..FLAT },
            Method::Bc => MethodSpec { low: Regularizer::Imitation, expert_data: ExpertData::DemoSteps, ..FLAT },
        }
    }

    /// The name on the command line.
    pub fn name(self) -> &'static str {
        match self {
            Method::CrispIrl => "crisp-irl",
            Method::CrispBc => "crisp-bc",
            Method::CrispRpl => "crisp-rpl",
            Method::Rpl => "rpl",
            Method::Hier => "hier",
            Method::HierNeg => "hier-neg",
            Method::Hac => "hac",
            Method::Saga => "saga",
            Method::Raps => "raps",
            Method::Flat => "flat",
            Method::Dac => "dac",
            Method::Bc => "bc",
        }
    }
}

impl std::fmt::Display for Method {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

impl std::str::FromStr for Method {
    type Err = String;

    fn from_str(s: &str) -> Result<Self, Self::Err> {
        Method::ALL.into_iter().find(|m| m.name() == s).ok_or_else(|| {
            let known: Vec<_> = Method::ALL.iter().map(|m| m.name()).collect();
            format!("unknown method {s:?} (known: {})", known.join(", "))
        })
    }
}

/// The spec of every method as a Markdown table, one row a method: what `docs/methods.md`
/// holds.
pub fn spec_table() -> String {
    use std::fmt::Write as _;
    let mut out = String::from(
        "| method | levels | parsing | high regularizer | low regularizer | primitive | expert data | subgoal testing | hindsight actions | miss penalty |\n|---|---|---|---|---|---|---|---|---|---|\n",
    );
    let yes = |b: bool| if b { "yes" } else { "no" };
    for m in Method::ALL {
        let s = m.spec();
        let levels = match s.levels {
            Levels::One => "1",
            Levels::Two => "2",
        };
        let high = if s.hierarchical() { format!("{:?}", s.high) } else { "-".into() };
        let _ = writeln!(
            out,
            "| {m} | {levels} | {:?} | {high} | {:?} | {:?} | {:?} | {} | {} | {} |",
            s.parsing,
            s.low,
            s.primitive,
            s.expert_data,
            yes(s.subgoal_testing),
            yes(s.hindsight_actions),
            yes(s.miss_penalty)
        );
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Every method's spec, as the paper and the baselines' papers describe them. A change of
    /// any method's behaviour shows here first.
    #[test]
    fn every_methods_spec_is_the_documented_one() {
        let expected = "\
| method | levels | parsing | high regularizer | low regularizer | primitive | expert data | subgoal testing | hindsight actions | miss penalty |
|---|---|---|---|---|---|---|---|---|---|
| crisp-irl | 2 | Pip | Lsgan | Lsgan | Learned | Subgoals | no | no | no |
| crisp-bc | 2 | Pip | Bc | Bc | Learned | Subgoals | no | no | no |
| crisp-rpl | 2 | Window | Lsgan | Lsgan | Learned | Subgoals | no | no | no |
| rpl | 2 | Window | Bc | Bc | Learned | Subgoals | no | no | no |
| hier | 2 | None | None | None | Learned | None | no | no | no |
| hier-neg | 2 | None | None | None | Learned | None | no | no | yes |
| hac | 2 | None | None | None | Learned | None | yes | yes | no |
| saga | 2 | None | Lsgan | None | Learned | RecentReach | no | no | no |
| raps | 2 | None | None | None | HandMade | None | no | no | no |
| flat | 1 | None | - | None | Learned | None | no | no | no |
| dac | 1 | None | - | Lsgan | Learned | DemoSteps | no | no | no |
| bc | 1 | None | - | Imitation | Learned | DemoSteps | no | no | no |
";
        assert_eq!(spec_table(), expected);
        let doc = include_str!("../../../docs/methods.md");
        assert!(doc.contains(expected), "docs/methods.md holds the table of `spec_table()`");
    }

    #[test]
    fn specs_are_consistent() {
        for m in Method::ALL {
            let s = m.spec();
            if !s.hierarchical() {
                assert_eq!((s.parsing, s.high, s.primitive), (Parsing::None, Regularizer::None, PrimitiveKind::Learned), "{m}: a flat method");
                assert!(!s.subgoal_testing && !s.hindsight_actions && !s.miss_penalty, "{m}");
            }
            assert_eq!(s.parsing != Parsing::None, s.expert_data == ExpertData::Subgoals, "{m}: parsing makes D_g");
            if s.expert_data == ExpertData::None {
                assert!(!s.high.is_some() && !s.low.is_some(), "{m}: a regularizer needs expert rows");
            }
            assert_eq!(m.name().parse::<Method>(), Ok(m));
        }
        assert!("crisp".parse::<Method>().expect_err("unknown").contains("crisp-irl"));
    }
}
