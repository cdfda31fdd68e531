//! A `.db3` opened as an untrusted file: SQLite's defensive mode, no trusted schema, no
//! views, triggers or attached files, length and heap limits, and a time budget per
//! statement that a progress handler enforces; `topics` and `messages` must be stored tables
//! (not views, virtual tables or computed columns), so that reading a bag runs no query the
//! file brings with it.

use crate::formats::FormatError;
use rusqlite::config::DbConfig;
use rusqlite::limits::Limit;
use rusqlite::{Connection, ErrorCode, OptionalExtension};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::time::{Duration, Instant};

/// The environment variable that sets the time budget of one statement, in seconds.
pub const BUDGET_VARIABLE: &str = "PUSHDRAG_SQLITE_SECONDS";
/// How long one statement on a bag file may run unless [`BUDGET_VARIABLE`] says otherwise.
pub const DEFAULT_STATEMENT_SECONDS: f64 = 10.0;
/// The longest string or blob (a message's data) SQLite hands over: 128 MiB.
pub const MESSAGE_LIMIT_BYTES: i32 = 128 * 1024 * 1024;
/// SQLite's heap, all connections together (SQLite answers "out of memory" past it).
const HEAP_LIMIT_BYTES: i64 = 512 * 1024 * 1024;
/// How many virtual-machine steps pass between two looks at the clock.
const STEPS_PER_CHECK: std::ffi::c_int = 1000;

/// The time budget of one statement, and whether the last one ran out of it.
pub(super) struct Budget {
    seconds: f64,
    started: Instant,
    /// Nanoseconds after `started` past which the running statement is interrupted.
    deadline_ns: Arc<AtomicU64>,
    ran_out: Arc<AtomicBool>,
}

impl Budget {
    /// The budget [`BUDGET_VARIABLE`] sets, else [`DEFAULT_STATEMENT_SECONDS`].
    pub(super) fn from_environment() -> Result<Budget, FormatError> {
        let seconds = match std::env::var(BUDGET_VARIABLE) {
            Ok(text) => text
                .trim()
                .parse::<f64>()
                .ok()
                .filter(|seconds| seconds.is_finite() && *seconds > 0.0)
                .ok_or_else(|| {
                    FormatError::new(format!(
                        "{BUDGET_VARIABLE}={text:?} is not a positive number of seconds"
                    ))
                })?,
            Err(_) => DEFAULT_STATEMENT_SECONDS,
        };
        Ok(Budget {
            seconds,
            started: Instant::now(),
            deadline_ns: Arc::new(AtomicU64::new(u64::MAX)),
            ran_out: Arc::new(AtomicBool::new(false)),
        })
    }

    /// Starts the clock of the next statement.
    pub(super) fn arm(&self) {
        let budget = Duration::try_from_secs_f64(self.seconds).unwrap_or(Duration::MAX);
        let deadline = self.started.elapsed().saturating_add(budget);
        let deadline_ns = u64::try_from(deadline.as_nanos()).unwrap_or(u64::MAX);
        self.deadline_ns.store(deadline_ns, Ordering::Relaxed);
        self.ran_out.store(false, Ordering::Relaxed);
    }

    /// Installs the progress handler that interrupts a statement past its deadline.
    fn watch(&self, connection: &mut Connection) -> rusqlite::Result<()> {
        let started = self.started;
        let deadline_ns = self.deadline_ns.clone();
        let ran_out = self.ran_out.clone();
        connection.progress_handler(
            STEPS_PER_CHECK,
            Some(move || {
                let now_ns = u64::try_from(started.elapsed().as_nanos()).unwrap_or(u64::MAX);
                let late = now_ns > deadline_ns.load(Ordering::Relaxed);
                if late {
                    ran_out.store(true, Ordering::Relaxed);
                }
                late
            }),
        )
    }

    /// SQLite's error in one line, saying so when it is the budget that ended the statement
    /// or the length limit that refused a value.
    pub(super) fn error(&self, error: rusqlite::Error) -> FormatError {
        match error.sqlite_error_code() {
            Some(ErrorCode::OperationInterrupted) if self.ran_out.load(Ordering::Relaxed) => {
                FormatError::new(format!(
                    "sqlite: a statement ran past its budget of {} s (a hostile or damaged \
                     file?); {BUDGET_VARIABLE}=SECONDS allows more",
                    self.seconds
                ))
            }
            Some(ErrorCode::TooBig) => FormatError::new(format!(
                "sqlite: a value is longer than the {} MiB a message may have",
                MESSAGE_LIMIT_BYTES / (1024 * 1024)
            )),
            _ => match error {
                rusqlite::Error::InvalidColumnType(_, column, kind) => FormatError::new(format!(
                    "sqlite: column `{column}` holds a value of type {kind}, not the type a \
                     rosbag2 bag stores there"
                )),
                error => {
                    FormatError::new(format!("sqlite: {}", error.to_string().replace('\n', " ")))
                }
            },
        }
    }
}

/// Runs a pragma, whether or not it answers with a row.
fn pragma(connection: &Connection, statement: &str) -> rusqlite::Result<()> {
    let mut statement = connection.prepare(statement)?;
    let mut rows = statement.query([])?;
    while rows.next()?.is_some() {}
    Ok(())
}

/// Sets every guard on a connection before it reads a byte of the file: defensive mode, no
/// trusted schema, views, triggers, attachments or extensions, query-only, temporary data in
/// memory, no memory map, SQLite's own cell checks, a length and a heap limit, no
/// checkpoint on close (a read never writes the user's file), and the budget's handler.
pub(super) fn harden(connection: &mut Connection, budget: &Budget) -> rusqlite::Result<()> {
    for (config, on) in [
        (DbConfig::SQLITE_DBCONFIG_DEFENSIVE, true),
        (DbConfig::SQLITE_DBCONFIG_TRUSTED_SCHEMA, false),
        (DbConfig::SQLITE_DBCONFIG_ENABLE_VIEW, false),
        (DbConfig::SQLITE_DBCONFIG_ENABLE_TRIGGER, false),
        (DbConfig::SQLITE_DBCONFIG_WRITABLE_SCHEMA, false),
        (DbConfig::SQLITE_DBCONFIG_ENABLE_ATTACH_CREATE, false),
        (DbConfig::SQLITE_DBCONFIG_ENABLE_ATTACH_WRITE, false),
        (DbConfig::SQLITE_DBCONFIG_NO_CKPT_ON_CLOSE, true),
    ] {
        connection.set_db_config(config, on)?;
    }
    for (limit, value) in [
        (Limit::SQLITE_LIMIT_LENGTH, MESSAGE_LIMIT_BYTES),
        (Limit::SQLITE_LIMIT_SQL_LENGTH, 64 * 1024),
        (Limit::SQLITE_LIMIT_ATTACHED, 0),
    ] {
        connection.set_limit(limit, value)?;
    }
    for statement in [
        "PRAGMA trusted_schema = OFF",
        "PRAGMA query_only = ON",
        "PRAGMA temp_store = MEMORY",
        "PRAGMA mmap_size = 0",
        "PRAGMA cell_size_check = ON",
    ] {
        pragma(connection, statement)?;
    }
    pragma(
        connection,
        &format!("PRAGMA hard_heap_limit = {HEAP_LIMIT_BYTES}"),
    )?;
    budget.watch(connection)
}

/// Reads a write-ahead log without a `-shm` file: exclusive locking mode keeps SQLite's
/// WAL index in heap memory (SQLite's docs, "WAL without shared memory"); with the lock-free
/// `unix-none` VFS taking that lock writes nothing either. Run before the first read.
pub(super) fn read_wal_in_memory(connection: &Connection) -> rusqlite::Result<()> {
    pragma(connection, "PRAGMA locking_mode = EXCLUSIVE")
}

/// Whether a `CREATE` statement's text makes a virtual table, read past spaces and
/// comments as SQLite's tokenizer does.
fn creates_virtual_table(sql: &str) -> bool {
    let mut words = Vec::new();
    let mut rest = sql;
    while words.len() < 2 {
        rest = rest.trim_start();
        if let Some(after) = rest.strip_prefix("--") {
            rest = after.split_once('\n').map_or("", |(_, next)| next);
        } else if let Some(after) = rest.strip_prefix("/*") {
            rest = after.split_once("*/").map_or("", |(_, next)| next);
        } else {
            let end = rest
                .find(|c: char| !c.is_ascii_alphanumeric() && c != '_')
                .unwrap_or(rest.len());
            if end == 0 {
                break;
            }
            words.push(rest[..end].to_ascii_uppercase());
            rest = &rest[end..];
        }
    }
    words == ["CREATE", "VIRTUAL"]
}

/// Checks that `name` is a stored table of plain columns: not missing, not a view, not a
/// virtual table, without a column SQLite computes on each read or one that hides the
/// rowid, and (`by_rowid`) with row ids, as its rows are read by them; each refusal names
/// the object.
pub(super) fn check_stored_table(
    connection: &Connection,
    budget: &Budget,
    name: &str,
    by_rowid: bool,
) -> Result<(), FormatError> {
    budget.arm();
    let found: Option<(String, i64, Option<String>)> = connection
        .query_row(
            "SELECT type, rootpage, sql FROM sqlite_schema WHERE name = ?1 COLLATE NOCASE",
            [name],
            |row| Ok((row.get(0)?, row.get(1).unwrap_or(0), row.get(2)?)),
        )
        .optional()
        .map_err(|error| budget.error(error))?;
    let Some((kind, root_page, sql)) = found else {
        return Err(FormatError::new(format!(
            "has no `{name}` table: not a rosbag2 sqlite3 bag"
        )));
    };
    if kind != "table" {
        return Err(FormatError::new(format!(
            "`{name}` is a {kind}, not a table: refused, as a {kind} runs a query of the \
             file's own (a rosbag2 bag stores its {name} in a table)"
        )));
    }
    if sql.as_deref().is_some_and(creates_virtual_table) || root_page <= 0 {
        return Err(FormatError::new(format!(
            "`{name}` is a virtual table, not a stored one: refused, as its module runs code \
             on the file's say (a rosbag2 bag stores its {name} in a table)"
        )));
    }
    budget.arm();
    let mut statement = connection
        .prepare("SELECT name, hidden FROM pragma_table_xinfo(?1)")
        .map_err(|error| budget.error(error))?;
    let mut rows = statement
        .query([name])
        .map_err(|error| budget.error(error))?;
    while let Some(row) = rows.next().map_err(|error| budget.error(error))? {
        let column: String = row.get(0).map_err(|error| budget.error(error))?;
        let hidden: i64 = row.get(1).map_err(|error| budget.error(error))?;
        if hidden != 0 {
            return Err(FormatError::new(format!(
                "`{name}` column `{column}` is computed (a generated column): refused, as \
                 SQLite would run the file's expression on every read"
            )));
        }
        if ["rowid", "oid", "_rowid_"]
            .iter()
            .any(|alias| column.eq_ignore_ascii_case(alias))
        {
            return Err(FormatError::new(format!(
                "`{name}` has a column named `{column}`, which hides the table's row ids"
            )));
        }
    }
    if by_rowid
        && connection
            .prepare(&format!("SELECT rowid FROM \"{name}\""))
            .is_err()
    {
        return Err(FormatError::new(format!(
            "`{name}` has no row ids (a WITHOUT ROWID table): refused, as a rosbag2 bag's \
             {name} are read by row id"
        )));
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_virtual_table_is_seen_past_case_spaces_and_comments() {
        assert!(creates_virtual_table(
            "CREATE VIRTUAL TABLE messages USING fts5(x)"
        ));
        assert!(creates_virtual_table(
            "  create/* x */\n -- y\n virtual table m using rtree(id, a, b)"
        ));
        assert!(!creates_virtual_table("CREATE TABLE messages(id INTEGER)"));
        assert!(!creates_virtual_table("CREATE TABLE virtual(id)"));
        assert!(!creates_virtual_table("/* unterminated"));
    }
}
