//! `snapshot` and `record`.

use crate::cli::Failure;
use crate::cli::args::{RecordArgs, SnapshotArgs};

pub fn snapshot(_args: &SnapshotArgs) -> Result<(), Failure> {
    Err(Failure::Runtime("snapshot: offscreen rendering is being built".into()))
}

pub fn record(_args: &RecordArgs) -> Result<(), Failure> {
    Err(Failure::Runtime("record: offscreen rendering is being built".into()))
}
