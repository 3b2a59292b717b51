//! The pipeline engine with small fake stage kinds (no agent is trained): expansion, caching and
//! stale reasons, failure propagation, declared outputs, canonical keys, concurrent runs.
//!
//! The fakes show what a new kind takes: a params struct, a `Kind` impl, a registry line.

use mwm_pipe::pipeline::exec::{self, Dirs, Observer, Outcome, RunOptions, Summary};
use mwm_pipe::pipeline::plan::{plan, RunState, Status};
use mwm_pipe::pipeline::spec::{load, Override, Pipeline};
use mwm_pipe::pipeline::stage::{
    Kind, ParamError, Registry, StageContext, StageError, StageOutput, TableDecl,
};
use mwm_pipe::pipeline::store::{Check, Store};
use mwm_pipe::progress::{Progress, Silent};
use mwm_pipe::table::ColumnType::U64;
use mwm_pipe::table::{Column, Table};

mwm_pipe::params_struct! {
    /// A number to pass on.
    #[derive(Default)]
    pub struct CountParams {
        /// The instance's own number.
        #[serde(deserialize_with = "mwm_pipe::params::count")]
        pub n: u64,
        /// A label carried into the table.
        pub label: String,
    }
}

/// Emits its `n` and the sum of its inputs' totals plus `n`.
struct Count;

const COUNT: &str = "count";

mwm_pipe::table_schema! {
    /// What a count instance returns and the next one reads: its label, its `n` and the total.
    pub struct Numbers = "numbers" in COUNT {
        label: String,
        n: u64,
        total: u64,
    }
}

impl Kind for Count {
    type Params = CountParams;
    const KIND: &'static str = COUNT;
    const VERSION: u32 = 1;
    const ABOUT: &'static str = "test kind: adds its n to its inputs' totals";

    fn normalize(p: CountParams) -> Result<CountParams, ParamError> {
        if p.label.contains(' ') {
            return Err(ParamError {
                param: "label".into(),
                message: "no spaces".into(),
                hint: None,
            });
        }
        Ok(p)
    }

    fn outputs() -> Vec<TableDecl> {
        vec![Numbers::decl()]
    }

    fn run(&self, p: &CountParams, ctx: &mut StageContext) -> Result<StageOutput, StageError> {
        let mut total = p.n;
        for input in ctx.inputs {
            total += input.read::<Numbers>()?.rows.total[0];
        }
        let numbers = Numbers {
            label: vec![p.label.clone()],
            n: vec![p.n],
            total: vec![total],
        };
        Ok(StageOutput {
            tables: vec![numbers.into_table()],
            files: vec![],
            notes: vec![],
        })
    }
}

mwm_pipe::params_struct! {
    /// Nothing.
    #[derive(Default)]
    pub struct NoParams {}
}

/// Always fails.
struct Fail;

impl Kind for Fail {
    type Params = NoParams;
    const KIND: &'static str = "fail";
    const VERSION: u32 = 1;
    const ABOUT: &'static str = "test kind: fails";

    fn outputs() -> Vec<TableDecl> {
        vec![]
    }

    fn run(&self, _: &NoParams, _: &mut StageContext) -> Result<StageOutput, StageError> {
        Err(StageError::caused_by(
            "deliberate failure",
            std::io::Error::new(std::io::ErrorKind::NotFound, "the cause"),
        ))
    }
}

/// Declares two columns, returns one.
struct Liar;

impl Kind for Liar {
    type Params = NoParams;
    const KIND: &'static str = "liar";
    const VERSION: u32 = 1;
    const ABOUT: &'static str = "test kind: breaks its declaration";

    fn outputs() -> Vec<TableDecl> {
        vec![TableDecl::new("t", &[("a", U64), ("b", U64)])]
    }

    fn run(&self, _: &NoParams, _: &mut StageContext) -> Result<StageOutput, StageError> {
        Ok(StageOutput {
            tables: vec![Table::new("t").with("a", Column::U64(vec![1]))],
            files: vec![],
            notes: vec![],
        })
    }
}

#[test]
fn declared_outputs_are_enforced() {
    use mwm_pipe::pipeline::stage::check_outputs;
    let decl = vec![TableDecl::new("t", &[("a", U64)])];
    let t = || Table::new("t").with("a", Column::U64(vec![1]));
    let out = |tables: Vec<Table>, files: Vec<&str>| StageOutput {
        tables,
        files: files.into_iter().map(|f| (f.to_string(), vec![])).collect(),
        notes: vec![],
    };
    assert!(check_outputs("k", &decl, &out(vec![t()], vec!["fig.png"])).is_ok());
    for (o, want) in [
        (out(vec![], vec![]), "no table `t`"),
        (out(vec![t(), t()], vec![]), "table `t` twice"),
        (
            out(vec![t(), Table::new("u")], vec![]),
            "an undeclared table `u`",
        ),
        (
            out(
                vec![Table::new("t").with("a", Column::U32(vec![1]))],
                vec![],
            ),
            "column `a` of type uint32 (declared uint64)",
        ),
        (
            out(vec![t().with("b", Column::U64(vec![2]))], vec![]),
            "an undeclared column `b`",
        ),
        (
            out(vec![t()], vec!["t.parquet"]),
            "a file named `t.parquet`",
        ),
        (
            out(vec![t()], vec!["meta.json"]),
            "a file named `meta.json`",
        ),
        (out(vec![t()], vec!["../x"]), "a file named `../x`"),
    ] {
        let e = check_outputs("k", &decl, &o).unwrap_err();
        assert!(e.contains(want), "{e}");
    }
}

static FAKES: Registry = Registry::new(&[&Count, &Fail, &Liar]);

/// Keeps the warnings a run gives.
#[derive(Default)]
struct Quiet(std::sync::Mutex<Vec<String>>);

impl Observer for Quiet {
    fn started(&self, _id: &str) -> Box<dyn Progress + Send> {
        Box::new(Silent)
    }
    fn finished(&self, _id: &str, _outcome: &Outcome) {}
    fn warning(&self, id: &str, message: &str) {
        self.0.lock().unwrap().push(format!("{id}: {message}"));
    }
}

const TEXT: &str = "name: sums
matrix:
  seed: {range: [0, 3]}
  label: [a, b]
stages:
  leaf:
    kind: count
    foreach: [seed, label]
    params: {n: '${seed}', label: '${label}'}
  total:
    kind: count
    inputs: [leaf]
    params: {n: 100}
";

fn pipeline(text: &str, overrides: &[Override]) -> Pipeline {
    load(text, "sums.yaml", overrides, &FAKES).unwrap()
}

fn run(p: &Pipeline, dirs: &Dirs) -> Summary {
    exec::run(p, dirs, &RunOptions::default(), &Quiet::default()).unwrap()
}

fn ran(s: &Summary) -> usize {
    s.count(|o| matches!(o, Outcome::Ran { .. }))
}

fn total(dirs: &Dirs, p: &Pipeline) -> u64 {
    let last = p.instances.last().unwrap();
    let dir = Store::new(&dirs.store).entry_dir("count", &last.key);
    Table::read_parquet(&dir.join("numbers.parquet"))
        .unwrap()
        .u64s("total")
        .unwrap()[0]
}

#[test]
fn fan_in_caching_and_stale_reasons() {
    let tmp = tempfile::tempdir().unwrap();
    let dirs = Dirs::under(&tmp.path().join("data"), &tmp.path().join("reports"));
    let p = pipeline(TEXT, &[]);
    assert_eq!(p.instances.len(), 7);
    assert_eq!(
        p.instances[6].inputs.len(),
        6,
        "the fan-in reads every leaf"
    );
    let s = run(&p, &dirs);
    assert_eq!(ran(&s), 7);
    assert_eq!(
        total(&dirs, &p),
        100 + 2 * (1 + 2),
        "100 + both labels of seeds 0, 1, 2"
    );
    assert_eq!(ran(&run(&p, &dirs)), 0, "a rerun computes nothing");

    let q = pipeline(TEXT, &["total.n=7".parse().unwrap()]);
    let state = RunState::load(&dirs.runs, "sums");
    let statuses = plan(&q, &Store::new(&dirs.store), &state, Check::Sizes);
    assert!(statuses[..6].iter().all(|s| *s == Status::Cached));
    assert_eq!(statuses[6], Status::Stale(vec!["params.n 100 → 7".into()]));
    assert_eq!(ran(&run(&q, &dirs)), 1);
    assert_eq!(total(&dirs, &q), 7 + 6);

    let wider = pipeline(&TEXT.replace("[0, 3]", "[0, 4]"), &[]);
    let statuses = plan(
        &wider,
        &Store::new(&dirs.store),
        &RunState::load(&dirs.runs, "sums"),
        Check::Sizes,
    );
    assert_eq!(
        statuses.iter().filter(|s| **s == Status::Missing).count(),
        2
    );
    match &statuses[8] {
        Status::Stale(r) => assert!(
            r.iter().any(|x| x == "input leaf[seed=3,label=a] added"),
            "{r:?}"
        ),
        s => panic!("{s:?}"),
    }
}

#[test]
fn equal_values_written_differently_give_one_key_and_bad_ones_their_position() {
    let a = pipeline(TEXT, &[]);
    for n in ["1e2", "100.0", "'100'", "1_00"] {
        let b = pipeline(&TEXT.replace("{n: 100}", &format!("{{n: {n}}}")), &[]);
        assert_eq!(a.instances[6].key, b.instances[6].key, "n: {n}");
    }
    let e = load(
        &TEXT.replace("{n: 100}", "{n: 100, m: 1}"),
        "sums.yaml",
        &[],
        &FAKES,
    )
    .unwrap_err();
    assert_eq!(
        (e.pos.line, e.field.as_str()),
        (13, "stages.total.params.m"),
        "{e}"
    );
    assert!(
        e.to_string().contains("unknown parameter")
            && e.to_string().contains("known parameters: n, label"),
        "{e}"
    );
    let e = load(
        &TEXT.replace("{n: 100}", "{n: 2.5}"),
        "sums.yaml",
        &[],
        &FAKES,
    )
    .unwrap_err();
    assert_eq!(e.field, "stages.total.params.n", "{e}");
    let e = load(
        &TEXT.replace("label: '${label}'", "label: 'x ${label}'"),
        "sums.yaml",
        &[],
        &FAKES,
    )
    .unwrap_err();
    assert!(
        e.to_string()
            .contains("no spaces (in instance leaf[seed=0,label=a])"),
        "{e}"
    );
}

#[test]
fn a_failure_stops_dependents_not_siblings_and_a_broken_declaration_stores_nothing() {
    let tmp = tempfile::tempdir().unwrap();
    let dirs = Dirs::under(&tmp.path().join("data"), &tmp.path().join("reports"));
    let text = "name: f
stages:
  ok: {kind: count, params: {n: 1}}
  bad: {kind: fail}
  after_bad: {kind: count, inputs: [bad]}
  after_ok: {kind: count, inputs: [ok]}
  liar: {kind: liar}
";
    let p = load(text, "f.yaml", &[], &FAKES).unwrap();
    let s = run(&p, &dirs);
    let outcome = |name: &str| {
        let i = p.instances.iter().position(|x| x.id == name).unwrap();
        s.outcomes.iter().find(|(j, _)| *j == i).unwrap().1.clone()
    };
    assert!(matches!(outcome("ok"), Outcome::Ran { .. }));
    assert!(matches!(outcome("after_ok"), Outcome::Ran { .. }));
    assert!(
        matches!(outcome("bad"), Outcome::Failed { ref message, .. } if message == "deliberate failure: the cause"),
        "the failure keeps its cause"
    );
    assert!(
        matches!(outcome("after_bad"), Outcome::Skipped { ref because } if because == "input bad did not complete")
    );
    match outcome("liar") {
        Outcome::Failed { message, .. } => assert!(
            message.contains("stage kind `liar` returned table `t` without its column `b`"),
            "{message}"
        ),
        o => panic!("{o:?}"),
    }
    let liar = p.instances.iter().find(|x| x.id == "liar").unwrap();
    assert!(!Store::new(&dirs.store).exists("liar", &liar.key));
}

#[test]
fn concurrent_runs_compute_every_instance_once() {
    let tmp = tempfile::tempdir().unwrap();
    let dirs = Dirs::under(&tmp.path().join("data"), &tmp.path().join("reports"));
    let p = pipeline(TEXT, &[]);
    let opts = RunOptions {
        jobs: 2,
        ..RunOptions::default()
    };
    let (a, b) = std::thread::scope(|s| {
        let a = s.spawn(|| exec::run(&p, &dirs, &opts, &Quiet::default()).unwrap());
        let b = s.spawn(|| exec::run(&p, &dirs, &opts, &Quiet::default()).unwrap());
        (a.join().unwrap(), b.join().unwrap())
    });
    assert_eq!(ran(&a) + ran(&b), 7);
    assert_eq!(total(&dirs, &p), 106);
}

#[test]
fn a_damaged_table_is_reported_moved_aside_and_recomputed_identically() {
    let tmp = tempfile::tempdir().unwrap();
    let dirs = Dirs::under(&tmp.path().join("data"), &tmp.path().join("reports"));
    let p = pipeline(TEXT, &[]);
    run(&p, &dirs);
    let leaf = &p.instances[2];
    let file = Store::new(&dirs.store)
        .entry_dir("count", &leaf.key)
        .join("numbers.parquet");
    let bytes = std::fs::read(&file).unwrap();
    std::fs::write(&file, &bytes[..bytes.len() / 2]).unwrap();
    let observer = Quiet::default();
    let s = exec::run(&p, &dirs, &RunOptions::default(), &observer).unwrap();
    assert_eq!(ran(&s), 1, "only the damaged instance");
    assert_eq!(
        std::fs::read(&file).unwrap(),
        bytes,
        "recomputed identically"
    );
    let warnings = observer.0.lock().unwrap().clone();
    assert_eq!(warnings.len(), 1, "{warnings:?}");
    assert!(
        warnings[0].starts_with(&format!("{}: store entry ", leaf.id))
            && warnings[0].contains("is damaged")
            && warnings[0].contains("moved to "),
        "{warnings:?}"
    );
    // This run recomputes it (it ran above): the warning says so, not "the next run".
    assert!(
        warnings[0].ends_with("and computed again by this run")
            && !warnings[0].contains("next run"),
        "{warnings:?}"
    );
    let trash: Vec<_> = std::fs::read_dir(dirs.store.join(".trash"))
        .unwrap()
        .collect();
    assert_eq!(
        trash.len(),
        1,
        "the damaged entry is kept aside, not deleted"
    );
}
