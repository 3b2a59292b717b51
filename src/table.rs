//! Columnar tables and their Parquet files: every stage output is one of these, so anything that reads
//! Parquet (polars, pandas, DuckDB) reads mwm-pipe's results directly.
//!
//! Writes are atomic (a temporary file in the same folder, fsynced, then renamed), so a killed
//! process never leaves a half-written table under the final name.
//!
//! Reads verify the CRC-32 of every page that carries one (parquet's `crc` feature; pyarrow writes
//! them with `write_page_checksum`, parquet-rs 57 writes none, so the store's own tables rely on
//! the BLAKE3 hashes of `meta.json`), and a damaged file is an error naming it, never a panic: the
//! decoder indexes by lengths read from the file, and some damage makes it panic.

use arrow_array::builder::{Float32Builder, Float64Builder, ListBuilder, UInt64Builder};
use arrow_array::{
    Array, ArrayRef, BooleanArray, Float32Array, Float64Array, Int64Array, ListArray, RecordBatch,
    StringArray, UInt32Array, UInt64Array,
};
use arrow_schema::{DataType, Field, Schema as ArrowSchema};
use parquet::arrow::arrow_reader::ParquetRecordBatchReaderBuilder;
use parquet::arrow::ArrowWriter;
use parquet::basic::Compression;
use parquet::file::metadata::KeyValue;
use parquet::file::properties::WriterProperties;
use std::io::Write;
use std::path::Path;
use std::sync::Arc;

/// One column's values. Equality is bitwise for floats, so NaN equals NaN and two tables are equal
/// exactly when their files would be.
#[derive(Debug, Clone)]
pub enum Column {
    U32(Vec<u32>),
    U64(Vec<u64>),
    I64(Vec<i64>),
    F32(Vec<f32>),
    F64(Vec<f64>),
    Bool(Vec<bool>),
    Str(Vec<String>),
    ListF32(Vec<Vec<f32>>),
    ListF64(Vec<Vec<f64>>),
    ListU64(Vec<Vec<u64>>),
    /// Nullable int64 (e.g. the action into a pose: none at an episode's start).
    OptI64(Vec<Option<i64>>),
    /// Nullable float64.
    OptF64(Vec<Option<f64>>),
}

impl PartialEq for Column {
    fn eq(&self, other: &Self) -> bool {
        fn bits32(a: &[f32], b: &[f32]) -> bool {
            a.len() == b.len() && a.iter().zip(b).all(|(x, y)| x.to_bits() == y.to_bits())
        }
        fn bits64(a: &[f64], b: &[f64]) -> bool {
            a.len() == b.len() && a.iter().zip(b).all(|(x, y)| x.to_bits() == y.to_bits())
        }
        match (self, other) {
            (Column::U32(a), Column::U32(b)) => a == b,
            (Column::U64(a), Column::U64(b)) => a == b,
            (Column::I64(a), Column::I64(b)) => a == b,
            (Column::F32(a), Column::F32(b)) => bits32(a, b),
            (Column::F64(a), Column::F64(b)) => bits64(a, b),
            (Column::Bool(a), Column::Bool(b)) => a == b,
            (Column::Str(a), Column::Str(b)) => a == b,
            (Column::ListF32(a), Column::ListF32(b)) => {
                a.len() == b.len() && a.iter().zip(b).all(|(x, y)| bits32(x, y))
            }
            (Column::ListF64(a), Column::ListF64(b)) => {
                a.len() == b.len() && a.iter().zip(b).all(|(x, y)| bits64(x, y))
            }
            (Column::ListU64(a), Column::ListU64(b)) => a == b,
            (Column::OptI64(a), Column::OptI64(b)) => a == b,
            (Column::OptF64(a), Column::OptF64(b)) => {
                a.len() == b.len()
                    && a.iter()
                        .zip(b)
                        .all(|(x, y)| x.map(f64::to_bits) == y.map(f64::to_bits))
            }
            _ => false,
        }
    }
}

/// A column's element type, as stage kinds declare their tables.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ColumnType {
    U32,
    U64,
    I64,
    F32,
    F64,
    Bool,
    Str,
    ListF32,
    ListF64,
    ListU64,
    OptI64,
    OptF64,
}

impl ColumnType {
    /// The Arrow type the Parquet file holds (what polars and pandas report).
    pub fn arrow_name(self) -> &'static str {
        match self {
            ColumnType::U32 => "uint32",
            ColumnType::U64 => "uint64",
            ColumnType::I64 => "int64",
            ColumnType::F32 => "float32",
            ColumnType::F64 => "float64",
            ColumnType::Bool => "bool",
            ColumnType::Str => "string",
            ColumnType::ListF32 => "list<float32>",
            ColumnType::ListF64 => "list<float64>",
            ColumnType::ListU64 => "list<uint64>",
            ColumnType::OptI64 => "int64 (nullable)",
            ColumnType::OptF64 => "float64 (nullable)",
        }
    }

    /// The type as errors about a table's columns name it.
    fn type_name(self) -> &'static str {
        match self {
            ColumnType::U32 => "u32",
            ColumnType::U64 => "u64",
            ColumnType::I64 => "i64",
            ColumnType::F32 => "f32",
            ColumnType::F64 => "f64",
            ColumnType::Bool => "bool",
            ColumnType::Str => "string",
            ColumnType::ListF32 => "list<f32>",
            ColumnType::ListF64 => "list<f64>",
            ColumnType::ListU64 => "list<u64>",
            ColumnType::OptI64 => "nullable i64",
            ColumnType::OptF64 => "nullable f64",
        }
    }
}

impl Column {
    pub fn len(&self) -> usize {
        match self {
            Column::U32(v) => v.len(),
            Column::U64(v) => v.len(),
            Column::I64(v) => v.len(),
            Column::F32(v) => v.len(),
            Column::F64(v) => v.len(),
            Column::Bool(v) => v.len(),
            Column::Str(v) => v.len(),
            Column::ListF32(v) => v.len(),
            Column::ListF64(v) => v.len(),
            Column::ListU64(v) => v.len(),
            Column::OptI64(v) => v.len(),
            Column::OptF64(v) => v.len(),
        }
    }

    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    pub fn column_type(&self) -> ColumnType {
        match self {
            Column::U32(_) => ColumnType::U32,
            Column::U64(_) => ColumnType::U64,
            Column::I64(_) => ColumnType::I64,
            Column::F32(_) => ColumnType::F32,
            Column::F64(_) => ColumnType::F64,
            Column::Bool(_) => ColumnType::Bool,
            Column::Str(_) => ColumnType::Str,
            Column::ListF32(_) => ColumnType::ListF32,
            Column::ListF64(_) => ColumnType::ListF64,
            Column::ListU64(_) => ColumnType::ListU64,
            Column::OptI64(_) => ColumnType::OptI64,
            Column::OptF64(_) => ColumnType::OptF64,
        }
    }

    fn type_name(&self) -> &'static str {
        self.column_type().type_name()
    }

    fn to_arrow(&self) -> ArrayRef {
        match self {
            Column::U32(v) => Arc::new(UInt32Array::from(v.clone())),
            Column::U64(v) => Arc::new(UInt64Array::from(v.clone())),
            Column::I64(v) => Arc::new(Int64Array::from(v.clone())),
            Column::F32(v) => Arc::new(Float32Array::from(v.clone())),
            Column::F64(v) => Arc::new(Float64Array::from(v.clone())),
            Column::Bool(v) => Arc::new(BooleanArray::from(v.clone())),
            Column::Str(v) => Arc::new(StringArray::from(v.clone())),
            Column::ListF32(v) => {
                let mut b = ListBuilder::new(Float32Builder::new());
                for row in v {
                    b.values().append_slice(row);
                    b.append(true);
                }
                Arc::new(b.finish())
            }
            Column::ListF64(v) => {
                let mut b = ListBuilder::new(Float64Builder::new());
                for row in v {
                    b.values().append_slice(row);
                    b.append(true);
                }
                Arc::new(b.finish())
            }
            Column::ListU64(v) => {
                let mut b = ListBuilder::new(UInt64Builder::new());
                for row in v {
                    b.values().append_slice(row);
                    b.append(true);
                }
                Arc::new(b.finish())
            }
            Column::OptI64(v) => Arc::new(Int64Array::from(v.clone())),
            Column::OptF64(v) => Arc::new(Float64Array::from(v.clone())),
        }
    }

    /// Whether the column may hold nulls (its Parquet field is declared nullable).
    fn nullable(&self) -> bool {
        matches!(self, Column::OptI64(_) | Column::OptF64(_))
    }

    /// The column of an Arrow array. A nullable int64/float64 field reads as a nullable column even
    /// when it holds no null, so a table reads back as it was written; nulls anywhere else are
    /// unsupported (`None`).
    fn from_arrow(a: &dyn Array, nullable: bool) -> Option<Column> {
        let any = a.as_any();
        match a.data_type() {
            DataType::Int64 if nullable => {
                let v = any.downcast_ref::<Int64Array>()?;
                return Some(Column::OptI64(v.iter().collect()));
            }
            DataType::Float64 if nullable => {
                let v = any.downcast_ref::<Float64Array>()?;
                return Some(Column::OptF64(v.iter().collect()));
            }
            _ => {}
        }
        if a.null_count() > 0 {
            return None;
        }
        Some(match a.data_type() {
            DataType::UInt32 => Column::U32(any.downcast_ref::<UInt32Array>()?.values().to_vec()),
            DataType::UInt64 => Column::U64(any.downcast_ref::<UInt64Array>()?.values().to_vec()),
            DataType::Int64 => Column::I64(any.downcast_ref::<Int64Array>()?.values().to_vec()),
            DataType::Float32 => Column::F32(any.downcast_ref::<Float32Array>()?.values().to_vec()),
            DataType::Float64 => Column::F64(any.downcast_ref::<Float64Array>()?.values().to_vec()),
            DataType::Boolean => {
                let b = any.downcast_ref::<BooleanArray>()?;
                Column::Bool((0..b.len()).map(|i| b.value(i)).collect())
            }
            DataType::Utf8 => {
                let s = any.downcast_ref::<StringArray>()?;
                Column::Str((0..s.len()).map(|i| s.value(i).to_string()).collect())
            }
            DataType::List(field) => {
                let l = any.downcast_ref::<ListArray>()?;
                let rows = 0..l.len();
                match field.data_type() {
                    DataType::Float32 => Column::ListF32(
                        rows.map(|i| {
                            l.value(i)
                                .as_any()
                                .downcast_ref::<Float32Array>()
                                .map(|x| x.values().to_vec())
                        })
                        .collect::<Option<_>>()?,
                    ),
                    DataType::Float64 => Column::ListF64(
                        rows.map(|i| {
                            l.value(i)
                                .as_any()
                                .downcast_ref::<Float64Array>()
                                .map(|x| x.values().to_vec())
                        })
                        .collect::<Option<_>>()?,
                    ),
                    DataType::UInt64 => Column::ListU64(
                        rows.map(|i| {
                            l.value(i)
                                .as_any()
                                .downcast_ref::<UInt64Array>()
                                .map(|x| x.values().to_vec())
                        })
                        .collect::<Option<_>>()?,
                    ),
                    _ => return None,
                }
            }
            _ => return None,
        })
    }

    fn append(&mut self, other: Column) -> bool {
        match (self, other) {
            (Column::U32(a), Column::U32(b)) => a.extend(b),
            (Column::U64(a), Column::U64(b)) => a.extend(b),
            (Column::I64(a), Column::I64(b)) => a.extend(b),
            (Column::F32(a), Column::F32(b)) => a.extend(b),
            (Column::F64(a), Column::F64(b)) => a.extend(b),
            (Column::Bool(a), Column::Bool(b)) => a.extend(b),
            (Column::Str(a), Column::Str(b)) => a.extend(b),
            (Column::ListF32(a), Column::ListF32(b)) => a.extend(b),
            (Column::ListF64(a), Column::ListF64(b)) => a.extend(b),
            (Column::ListU64(a), Column::ListU64(b)) => a.extend(b),
            (Column::OptI64(a), Column::OptI64(b)) => a.extend(b),
            (Column::OptF64(a), Column::OptF64(b)) => a.extend(b),
            _ => return false,
        }
        true
    }
}

/// A Rust type one table column holds: what a [`table_schema!`](crate::table_schema) field is a
/// `Vec` of, so a schema names each column's type once and gets its [`ColumnType`], its writer and
/// its reader from it.
pub trait Element: Sized + Clone {
    const TYPE: ColumnType;
    fn column(values: Vec<Self>) -> Column;
    fn values(column: &Column) -> Option<&Vec<Self>>;
}

macro_rules! element {
    ($($t:ty => $v:ident),* $(,)?) => {
        $(impl Element for $t {
            const TYPE: ColumnType = ColumnType::$v;
            fn column(values: Vec<Self>) -> Column {
                Column::$v(values)
            }
            fn values(column: &Column) -> Option<&Vec<Self>> {
                match column {
                    Column::$v(v) => Some(v),
                    _ => None,
                }
            }
        })*
    };
}
element!(
    u32 => U32,
    u64 => U64,
    i64 => I64,
    f32 => F32,
    f64 => F64,
    bool => Bool,
    String => Str,
    Vec<f32> => ListF32,
    Vec<f64> => ListF64,
    Vec<u64> => ListU64,
    Option<i64> => OptI64,
    Option<f64> => OptF64,
);

/// A table schema declared with [`table_schema!`](crate::table_schema): its name and its typed
/// reader, so code that consumes another kind's tables (the report's figures) names the schema
/// type rather than a table name and column strings.
pub trait Schema: Sized {
    const NAME: &'static str;
    fn from_table(t: &Table) -> Result<Self, TableError>;
}

/// A table one kind writes and others read (declared in src/schemas/): its schema and the kinds
/// it belongs to, so that a reader names only the type and cannot ask the wrong kind for it.
pub trait Contract: Schema {
    /// The kinds whose instances write the table (`crate::schemas::kind`): the first makes it;
    /// any other passes on a selection of its rows under the same name and columns (the checkpoint
    /// kind's `checkpoints`, which adds a column).
    const KINDS: &'static [&'static str];
}

/// A table a stage kind promises to return: its name and columns in order (made by
/// [`table_schema!`](crate::table_schema), checked against every instance's output).
#[derive(Debug, Clone, PartialEq)]
pub struct TableDecl {
    pub name: &'static str,
    pub columns: Vec<(&'static str, ColumnType)>,
}

impl TableDecl {
    /// A declaration from a column list built at run time; a fixed schema is a
    /// [`table_schema!`](crate::table_schema).
    pub fn new(name: &'static str, columns: &[(&'static str, ColumnType)]) -> TableDecl {
        TableDecl {
            name,
            columns: columns.to_vec(),
        }
    }
}

/// Declares a table's schema once — its name and its columns in order, each a field with a Rust
/// element type — and derives from that one list the struct of column vectors that fills the
/// table, its [`TableDecl`] (`decl()`), its writer (`into_table()`) and its reader
/// (`from_table()`), so a declaration and the code that writes or reads it cannot disagree.
///
/// `struct S = "name" in kind::TRAIN { … }` makes the table a [`Contract`] of that kind (or kinds,
/// comma-separated): what other kinds, the figures and the findings may read of it (src/schemas/).
///
/// A field is named as its column unless `as "name"` says otherwise (a column `return`). A tail
/// `; ..field: T = NAMES` after the fixed columns adds one `T` column per name of the constant
/// list `NAMES`, filled from `field: Vec<Vec<T>>` in that order (one column per trajectory feature).
#[macro_export]
macro_rules! table_schema {
    (
        $(#[$meta:meta])*
        $vis:vis struct $name:ident = $table:literal $(in $($kind:path),+)? {
            $(
                $(#[doc = $doc:literal])*
                $field:ident $(as $col:literal)?: $ty:ty
            ),* $(,)?
            $(; .. $(#[doc = $rdoc:literal])* $rest:ident: $rty:ty = $names:expr $(,)?)?
        }
    ) => {
        $(#[$meta])*
        #[derive(Debug, Clone, Default)]
        $vis struct $name {
            $($(#[doc = $doc])* pub $field: Vec<$ty>,)*
            $($(#[doc = $rdoc])* pub $rest: Vec<Vec<$rty>>,)?
        }

        #[allow(dead_code)]
        impl $name {
            pub const NAME: &'static str = $table;
            /// The fixed columns (all of them unless the schema ends in `..`).
            pub const COLUMNS: &'static [(&'static str, $crate::table::ColumnType)] = &[$((
                $crate::table_schema!(@col $field $($col)?),
                <$ty as $crate::table::Element>::TYPE,
            ),)*];

            pub fn decl() -> $crate::table::TableDecl {
                #[allow(unused_mut)]
                let mut columns = Self::COLUMNS.to_vec();
                $(columns.extend(
                    $names.iter().map(|n| (*n, <$rty as $crate::table::Element>::TYPE)),
                );)?
                $crate::table::TableDecl { name: Self::NAME, columns }
            }

            /// The table, columns in declared order, without metadata.
            pub fn into_table(self) -> $crate::table::Table {
                #[allow(unused_mut)]
                let mut columns = vec![$((
                    $crate::table_schema!(@col $field $($col)?).to_string(),
                    <$ty as $crate::table::Element>::column(self.$field),
                ),)*];
                $(columns.extend($names.iter().zip(self.$rest).map(|(n, v)| {
                    (n.to_string(), <$rty as $crate::table::Element>::column(v))
                }));)?
                $crate::table::Table {
                    name: Self::NAME.to_string(),
                    columns,
                    metadata: Vec::new(),
                }
            }

            /// The declared columns of `t` (a copy; other columns are ignored), or an error naming
            /// the table and the first column that is missing or of another type.
            pub fn from_table(t: &$crate::table::Table) -> Result<Self, $crate::table::TableError> {
                Ok($name {
                    $($field: t
                        .values::<$ty>($crate::table_schema!(@col $field $($col)?))?
                        .clone(),)*
                    $($rest: $names
                        .iter()
                        .map(|n| t.values::<$rty>(n).cloned())
                        .collect::<Result<_, _>>()?,)?
                })
            }
        }

        impl $crate::table::Schema for $name {
            const NAME: &'static str = $table;
            fn from_table(t: &$crate::table::Table) -> Result<Self, $crate::table::TableError> {
                $name::from_table(t)
            }
        }

        $(impl $crate::table::Contract for $name {
            const KINDS: &'static [&'static str] = &[$($kind),+];
        })?
    };
    (@col $field:ident) => {
        stringify!($field)
    };
    (@col $field:ident $col:literal) => {
        $col
    };
}

/// Error reading, writing or using a table; always names the file (or table) and the column.
#[derive(Debug, thiserror::Error)]
pub enum TableError {
    #[error("{path}: {message}")]
    Io { path: String, message: String },
    #[error("{path}: not a readable Parquet table ({message})")]
    Corrupt { path: String, message: String },
    #[error("{table}: column `{column}` {message}")]
    Column {
        table: String,
        column: String,
        message: String,
    },
}

/// Named columns of equal length, plus key–value metadata stored in the Parquet footer.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Table {
    pub name: String,
    pub columns: Vec<(String, Column)>,
    pub metadata: Vec<(String, String)>,
}

impl Table {
    pub fn new(name: &str) -> Self {
        Table {
            name: name.to_string(),
            ..Table::default()
        }
    }

    /// Adds a column (builder style).
    pub fn with(mut self, name: &str, column: Column) -> Self {
        self.columns.push((name.to_string(), column));
        self
    }

    pub fn with_meta(mut self, key: &str, value: impl Into<String>) -> Self {
        self.metadata.push((key.to_string(), value.into()));
        self
    }

    pub fn num_rows(&self) -> usize {
        self.columns.first().map_or(0, |(_, c)| c.len())
    }

    pub fn meta(&self, key: &str) -> Option<&str> {
        self.metadata
            .iter()
            .find(|(k, _)| k == key)
            .map(|(_, v)| v.as_str())
    }

    pub fn column(&self, name: &str) -> Result<&Column, TableError> {
        self.columns
            .iter()
            .find(|(n, _)| n == name)
            .map(|(_, c)| c)
            .ok_or_else(|| self.col_err(name, "is missing".into()))
    }

    fn col_err(&self, column: &str, message: String) -> TableError {
        TableError::Column {
            table: self.name.clone(),
            column: column.to_string(),
            message,
        }
    }

    /// Column `name` as values of `T` (any [`Element`] type).
    pub fn values<T: Element>(&self, name: &str) -> Result<&Vec<T>, TableError> {
        let c = self.column(name)?;
        T::values(c).ok_or_else(|| {
            self.col_err(
                name,
                format!(
                    "has type {}, expected {}",
                    c.type_name(),
                    T::TYPE.type_name()
                ),
            )
        })
    }

    pub fn f64s(&self, name: &str) -> Result<&Vec<f64>, TableError> {
        self.values(name)
    }

    pub fn f32s(&self, name: &str) -> Result<&Vec<f32>, TableError> {
        self.values(name)
    }

    pub fn u64s(&self, name: &str) -> Result<&Vec<u64>, TableError> {
        self.values(name)
    }

    pub fn u32s(&self, name: &str) -> Result<&Vec<u32>, TableError> {
        self.values(name)
    }

    pub fn bools(&self, name: &str) -> Result<&Vec<bool>, TableError> {
        self.values(name)
    }

    pub fn strs(&self, name: &str) -> Result<&Vec<String>, TableError> {
        self.values(name)
    }

    pub fn list_f32s(&self, name: &str) -> Result<&Vec<Vec<f32>>, TableError> {
        self.values(name)
    }

    pub fn list_f64s(&self, name: &str) -> Result<&Vec<Vec<f64>>, TableError> {
        self.values(name)
    }

    pub fn list_u64s(&self, name: &str) -> Result<&Vec<Vec<u64>>, TableError> {
        self.values(name)
    }

    pub fn i64s(&self, name: &str) -> Result<&Vec<i64>, TableError> {
        self.values(name)
    }

    pub fn opt_i64s(&self, name: &str) -> Result<&Vec<Option<i64>>, TableError> {
        self.values(name)
    }

    pub fn opt_f64s(&self, name: &str) -> Result<&Vec<Option<f64>>, TableError> {
        self.values(name)
    }

    fn check(&self) -> Result<(), TableError> {
        let n = self.num_rows();
        for (name, c) in &self.columns {
            if c.len() != n {
                return Err(
                    self.col_err(name, format!("has {} rows, the first column {n}", c.len()))
                );
            }
        }
        Ok(())
    }

    /// Writes the table as Parquet (snappy), atomically.
    pub fn write_parquet(&self, path: &Path) -> Result<(), TableError> {
        self.check()?;
        let p = path.display().to_string();
        let io = |e: &dyn std::fmt::Display| TableError::Io {
            path: p.clone(),
            message: e.to_string(),
        };
        let fields: Vec<Field> = self
            .columns
            .iter()
            .map(|(n, c)| Field::new(n, c.to_arrow().data_type().clone(), c.nullable()))
            .collect();
        let schema = Arc::new(ArrowSchema::new(fields));
        let arrays: Vec<ArrayRef> = self.columns.iter().map(|(_, c)| c.to_arrow()).collect();
        let batch = RecordBatch::try_new(schema.clone(), arrays).map_err(|e| io(&e))?;
        let kv: Vec<KeyValue> = self
            .metadata
            .iter()
            .map(|(k, v)| KeyValue::new(k.clone(), v.clone()))
            .chain(std::iter::once(KeyValue::new(
                "mwm_pipe.table".into(),
                self.name.clone(),
            )))
            .collect();
        let props = WriterProperties::builder()
            .set_compression(Compression::SNAPPY)
            .set_key_value_metadata(Some(kv))
            .build();
        let tmp = crate::fsutil::temp_name(path);
        let guard = crate::interrupt::register(tmp.clone());
        // An I/O failure (a full disk) is reported with the system's message, not as the Parquet
        // writer wraps it (`External: …`, `fail to get inner writer: "…"`).
        let first_io_error = std::sync::Arc::new(std::sync::Mutex::new(None::<String>));
        let seen = first_io_error.clone();
        let written = (|| {
            let file = std::fs::File::create(&tmp).map_err(|e| e.to_string())?;
            let file = Recording { file, seen };
            let parquet = |e: parquet::errors::ParquetError| e.to_string();
            let mut writer = ArrowWriter::try_new(file, schema, Some(props)).map_err(parquet)?;
            writer.write(&batch).map_err(parquet)?;
            let file = writer.into_inner().map_err(parquet)?;
            file.file.sync_all().map_err(|e| e.to_string())
        })()
        .map_err(|message| {
            first_io_error
                .lock()
                .ok()
                .and_then(|e| e.clone())
                .unwrap_or(message)
        });
        let done = match written {
            Ok(()) => guard.finish(|| std::fs::rename(&tmp, path).map_err(|e| io(&e))),
            Err(e) => Err(io(&e)),
        };
        if done.is_err() {
            // A full disk must not stay full of our own temporaries.
            let _ = std::fs::remove_file(&tmp);
        }
        done
    }

    /// Reads a Parquet table written by [`Table::write_parquet`] (or any flat Parquet file of the
    /// supported column types).
    pub fn read_parquet(path: &Path) -> Result<Table, TableError> {
        let p = path.display().to_string();
        let file = std::fs::File::open(path).map_err(|e| TableError::Io {
            path: p.clone(),
            message: format!("cannot open: {e}"),
        })?;
        Table::read_from(file, p)
    }

    /// Reads a Parquet file held in memory (one built into the binary, or bytes a fuzzer made);
    /// `origin` names it in errors.
    pub fn parquet_from_bytes(
        bytes: impl Into<bytes::Bytes>,
        origin: &str,
    ) -> Result<Table, TableError> {
        Table::read_from(bytes.into(), origin.to_string())
    }

    fn read_from<R: parquet::file::reader::ChunkReader + 'static>(
        source: R,
        p: String,
    ) -> Result<Table, TableError> {
        match catch_quietly(|| Table::decode(source, &p)) {
            Ok(read) => read,
            Err(panic) => Err(TableError::Corrupt {
                path: p,
                message: format!("the Parquet decoder failed on damaged data: {panic}"),
            }),
        }
    }

    fn decode<R: parquet::file::reader::ChunkReader + 'static>(
        source: R,
        p: &str,
    ) -> Result<Table, TableError> {
        let p = p.to_string();
        let corrupt = |e: &dyn std::fmt::Display| TableError::Corrupt {
            path: p.clone(),
            message: e.to_string(),
        };
        let builder = ParquetRecordBatchReaderBuilder::try_new(source).map_err(|e| corrupt(&e))?;
        let mut metadata: Vec<(String, String)> = builder
            .metadata()
            .file_metadata()
            .key_value_metadata()
            .map(|kv| {
                kv.iter()
                    .filter(|k| k.key != "ARROW:schema")
                    .map(|k| (k.key.clone(), k.value.clone().unwrap_or_default()))
                    .collect()
            })
            .unwrap_or_default();
        let name = metadata
            .iter()
            .position(|(k, _)| k == "mwm_pipe.table")
            .map(|i| metadata.remove(i).1)
            .unwrap_or_else(|| p.clone());
        let schema = builder.schema().clone();
        let reader = builder.build().map_err(|e| corrupt(&e))?;
        let mut columns: Vec<(String, Column)> = Vec::new();
        for batch in reader {
            let batch = batch.map_err(|e| corrupt(&e))?;
            for (k, field) in schema.fields().iter().enumerate() {
                let col = Column::from_arrow(batch.column(k).as_ref(), field.is_nullable())
                    .ok_or_else(|| TableError::Column {
                        table: p.clone(),
                        column: field.name().clone(),
                        message: format!("has unsupported type {} or nulls", field.data_type()),
                    })?;
                match columns.get_mut(k) {
                    Some((_, c)) => {
                        c.append(col);
                    }
                    None => columns.push((field.name().clone(), col)),
                }
            }
        }
        if columns.is_empty() {
            for field in schema.fields() {
                let empty = Column::from_arrow(
                    arrow_array::new_empty_array(field.data_type()).as_ref(),
                    field.is_nullable(),
                )
                .ok_or_else(|| {
                    corrupt(&format!("column `{}` has unsupported type", field.name()))
                })?;
                columns.push((field.name().clone(), empty));
            }
        }
        Ok(Table {
            name,
            columns,
            metadata,
        })
    }
}

thread_local! {
    /// Whether a panic on this thread is one [`catch_quietly`] turns into an error.
    static CATCHING: std::cell::Cell<bool> = const { std::cell::Cell::new(false) };
}

/// Runs `f`, returning its panic's message instead of unwinding further. The panic hook (installed
/// once, forwarding every other panic to the hook it replaced) stays silent for it, so a damaged
/// file reads as one error line, not a panic report followed by the error.
fn catch_quietly<T>(f: impl FnOnce() -> T) -> Result<T, String> {
    static HOOK: std::sync::Once = std::sync::Once::new();
    HOOK.call_once(|| {
        let previous = std::panic::take_hook();
        std::panic::set_hook(Box::new(move |info| {
            if !CATCHING.with(std::cell::Cell::get) {
                previous(info);
            }
        }));
    });
    let outer = CATCHING.with(|c| c.replace(true));
    // The decoder's state is dropped with the panic; nothing half-updated outlives it.
    let result = std::panic::catch_unwind(std::panic::AssertUnwindSafe(f));
    CATCHING.with(|c| c.set(outer));
    result.map_err(|payload| {
        payload
            .downcast_ref::<String>()
            .cloned()
            .or_else(|| payload.downcast_ref::<&str>().map(|s| s.to_string()))
            .unwrap_or_else(|| "a panic without a message".into())
    })
}

/// A file that remembers the first I/O error written through it.
struct Recording {
    file: std::fs::File,
    seen: std::sync::Arc<std::sync::Mutex<Option<String>>>,
}

impl Recording {
    fn note<T>(&self, r: std::io::Result<T>) -> std::io::Result<T> {
        if let Err(e) = &r {
            if let Ok(mut seen) = self.seen.lock() {
                seen.get_or_insert_with(|| e.to_string());
            }
        }
        r
    }
}

impl Write for Recording {
    fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
        let r = self.file.write(buf);
        self.note(r)
    }

    fn flush(&mut self) -> std::io::Result<()> {
        let r = self.file.flush();
        self.note(r)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sample() -> Table {
        Table::new("sample")
            .with("update", Column::U64(vec![0, 1, 2]))
            .with("loss", Column::F64(vec![0.5, f64::NAN, -1.25]))
            .with("len", Column::F32(vec![1.0, 2.0, 3.0]))
            .with("ok", Column::Bool(vec![true, false, true]))
            .with("name", Column::Str(vec!["a".into(), "b".into(), "".into()]))
            .with(
                "values",
                Column::ListF32(vec![vec![1.0, 2.0], vec![], vec![3.0]]),
            )
            .with(
                "exact",
                Column::ListF64(vec![vec![0.1], vec![0.2, 0.3], vec![]]),
            )
            .with(
                "shape",
                Column::ListU64(vec![vec![48, 24], vec![16], vec![]]),
            )
            .with("env", Column::U32(vec![7, 8, 9]))
            .with("i", Column::I64(vec![-1, 0, 1]))
            .with("action", Column::OptI64(vec![None, Some(3), Some(0)]))
            .with(
                "reward",
                Column::OptF64(vec![None, Some(f64::NAN), Some(1.0)]),
            )
            .with("never_null", Column::OptF64(vec![Some(0.5); 3]))
            .with_meta("seed", "3")
    }

    #[test]
    fn parquet_round_trip_keeps_values_and_metadata() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("t.parquet");
        let t = sample();
        t.write_parquet(&path).unwrap();
        let back = Table::read_parquet(&path).unwrap();
        assert_eq!(back.name, "sample");
        assert_eq!(back.meta("seed"), Some("3"));
        assert_eq!(back.num_rows(), 3);
        assert!(back.f64s("loss").unwrap()[1].is_nan());
        assert_eq!(back, t, "bitwise equal, NaN included");
        let leftovers: Vec<_> = std::fs::read_dir(dir.path()).unwrap().collect();
        assert_eq!(leftovers.len(), 1, "no temporary file is left behind");
    }

    #[test]
    fn errors_name_the_file_or_column() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("bad.parquet");
        std::fs::write(&path, b"PAR1 not really").unwrap();
        let e = Table::read_parquet(&path).unwrap_err().to_string();
        assert!(
            e.contains("bad.parquet") && e.contains("not a readable Parquet table"),
            "{e}"
        );
        let t = sample();
        let e = t.f64s("update").unwrap_err().to_string();
        assert_eq!(e, "sample: column `update` has type u64, expected f64");
        let e = t.column("nope").unwrap_err().to_string();
        assert_eq!(e, "sample: column `nope` is missing");
        let ragged = Table::new("r")
            .with("a", Column::U64(vec![1]))
            .with("b", Column::U64(vec![]));
        assert!(ragged.write_parquet(&path).is_err());
    }
}
