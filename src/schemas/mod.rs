//! The contracts between stage kinds: the schemas of tables that one kind writes and another reads.
//! A schema lives here, below both the writer and the reader, so neither imports the other and a
//! renamed column fails to compile in every reader instead of turning into a silent "no data".

pub mod report;
