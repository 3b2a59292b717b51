//! `echo`: returns its `text` param as a one-row table.

use super::{Kind, StageContext, StageError, StageOutput, TableDecl};

crate::params_struct! {
    /// What to echo.
    #[derive(Default)]
    pub struct EchoParams {
        /// The text to return.
        pub text: String,
    }
}

crate::table_schema! {
    /// The echoed text, one row.
    pub struct EchoTable = "echo" {
        text: String,
    }
}

pub struct Echo;

impl Kind for Echo {
    type Params = EchoParams;
    const KIND: &'static str = "echo";
    const VERSION: u32 = 1;
    const ABOUT: &'static str = "returns its text";

    fn outputs() -> Vec<TableDecl> {
        vec![EchoTable::decl()]
    }

    fn run(&self, p: &EchoParams, _: &mut StageContext) -> Result<StageOutput, StageError> {
        let table = EchoTable {
            text: vec![p.text.clone()],
        };
        Ok(StageOutput {
            tables: vec![table.into_table()],
            ..Default::default()
        })
    }
}
