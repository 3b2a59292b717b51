//! docs/stages.md's "add a kind" example, compiled and run: the file its diff adds is
//! tests/stage_example/echo.rs (a test checks the two are the same text), compiled here against the
//! library's `stages` items, so the documented example cannot rot.

use mwm_pipe::pipeline::exec::{self, Dirs, Observer, Outcome, RunOptions};
use mwm_pipe::pipeline::spec::load;
use mwm_pipe::pipeline::stage::Registry;
use mwm_pipe::pipeline::store::Store;
use mwm_pipe::progress::{Progress, Silent};
use mwm_pipe::table::Table;

// What `super::…` and `crate::…` name in a file of src/stages/; here, the library's items.
use mwm_pipe::stages::{Kind, StageContext, StageError, StageOutput, TableDecl};
use mwm_pipe::{params_struct, table_schema};

#[path = "stage_example/echo.rs"]
mod echo;

static KINDS: Registry = Registry::new(&[&echo::Echo]);

struct Quiet;

impl Observer for Quiet {
    fn started(&self, _id: &str) -> Box<dyn Progress + Send> {
        Box::new(Silent)
    }
    fn finished(&self, _id: &str, _outcome: &Outcome) {}
}

/// The lines the doc's diff adds as `src/stages/echo.rs`, without their `+`.
fn documented_file() -> String {
    let doc = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/docs/stages.md"))
        .expect("docs/stages.md");
    let mut lines = doc.lines().skip_while(|l| *l != "+++ b/src/stages/echo.rs");
    assert!(
        lines.next().is_some(),
        "docs/stages.md has no diff adding src/stages/echo.rs"
    );
    let body: Vec<&str> = lines
        .take_while(|l| l.starts_with('+'))
        .map(|l| &l[1..])
        .collect();
    body.join("\n") + "\n"
}

#[test]
fn the_documented_kind_is_the_compiled_one() {
    let compiled = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/tests/stage_example/echo.rs"
    ))
    .expect("tests/stage_example/echo.rs");
    assert_eq!(documented_file(), compiled);
}

#[test]
fn the_documented_kind_runs_in_a_pipeline_and_stores_its_table() {
    let tmp = tempfile::tempdir().unwrap();
    let dirs = Dirs::under(&tmp.path().join("data"), &tmp.path().join("reports"));
    let text = "name: hello\nstages:\n  say:\n    kind: echo\n    params: {text: hi there}\n";
    let p = load(text, "hello.yaml", &[], &KINDS).unwrap();
    let summary = exec::run(&p, &dirs, &RunOptions::default(), &Quiet).unwrap();
    assert_eq!(summary.count(|o| matches!(o, Outcome::Ran { .. })), 1);
    let dir = Store::new(&dirs.store).entry_dir("echo", &p.instances[0].key);
    let t = Table::read_parquet(&dir.join("echo.parquet")).unwrap();
    assert_eq!(t.strs("text").unwrap(), &vec!["hi there".to_string()]);
    let e = load(
        "name: hello\nstages:\n  say:\n    kind: echo\n    params: {txt: hi}\n",
        "hello.yaml",
        &[],
        &KINDS,
    )
    .unwrap_err();
    assert_eq!(
        (e.pos.line, e.field.as_str()),
        (5, "stages.say.params.txt"),
        "{e}"
    );
}
