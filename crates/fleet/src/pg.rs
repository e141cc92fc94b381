//! The fleet's PostgreSQL: connection and versioned migrations. The migrations are the files
//! `crates/fleet/migrations/NNNN_*.sql`, compiled in; each is applied once, in order, in its
//! own transaction, and recorded in `schema_migrations` with a checksum so that an edited
//! released migration is refused rather than silently skipped. Workers starting together
//! take an advisory lock, so one applies and the others find it done.

use tokio_postgres::{Client, NoTls};

use crate::error::{FleetError, Result};

/// One migration: its version, name and SQL.
#[derive(Debug, Clone, Copy)]
pub struct Migration {
    pub version: i32,
    pub name: &'static str,
    pub sql: &'static str,
}

/// Every migration, oldest first. Append; never edit a released one.
pub const MIGRATIONS: &[Migration] = &[
    Migration {
        version: 1,
        name: "0001_crossings",
        sql: include_str!("../migrations/0001_crossings.sql"),
    },
    Migration {
        version: 2,
        name: "0002_fleet_statistic",
        sql: include_str!("../migrations/0002_fleet_statistic.sql"),
    },
    Migration {
        version: 10,
        name: "0010_web_accounts",
        sql: include_str!("../migrations/0010_web_accounts.sql"),
    },
    Migration {
        version: 11,
        name: "0011_web_indexes",
        sql: include_str!("../migrations/0011_web_indexes.sql"),
    },
    Migration {
        version: 12,
        name: "0012_bridge_summary",
        sql: include_str!("../migrations/0012_bridge_summary.sql"),
    },
    Migration {
        version: 13,
        name: "0013_web_session_hash",
        sql: include_str!("../migrations/0013_web_session_hash.sql"),
    },
    Migration {
        version: 14,
        name: "0014_trailer_counts",
        sql: include_str!("../migrations/0014_trailer_counts.sql"),
    },
    Migration {
        version: 15,
        name: "0015_evaluation_schedule",
        sql: include_str!("../migrations/0015_evaluation_schedule.sql"),
    },
    Migration {
        version: 16,
        name: "0016_statistic_columns",
        sql: include_str!("../migrations/0016_statistic_columns.sql"),
    },
];

/// Key of the advisory lock held while migrating.
const MIGRATION_LOCK: i64 = 0x6472_6976_6562_7931;

fn checksum(sql: &str) -> i64 {
    i64::from(crc32fast::hash(sql.as_bytes()))
}

/// Connects; the connection's task runs on the current tokio runtime.
pub async fn connect(conn_str: &str) -> Result<Client> {
    let (client, connection) = tokio_postgres::connect(conn_str, NoTls)
        .await
        .map_err(FleetError::pg(format!("connecting ({})", redact(conn_str))))?;
    tokio::spawn(async move {
        if let Err(e) = connection.await {
            tracing::warn!(error = %e, "postgres connection ended");
        }
    });
    Ok(client)
}

/// The connection string without its password.
fn redact(conn_str: &str) -> String {
    conn_str
        .split_whitespace()
        .map(|kv| {
            if kv.starts_with("password=") {
                "password=***"
            } else {
                kv
            }
        })
        .collect::<Vec<_>>()
        .join(" ")
}

/// Applies the migrations not yet applied; returns the versions it applied.
pub async fn migrate(client: &mut Client) -> Result<Vec<i32>> {
    client
        .execute("SELECT pg_advisory_lock($1)", &[&MIGRATION_LOCK])
        .await
        .map_err(FleetError::pg("taking the migration lock"))?;
    let result = migrate_locked(client).await;
    let unlock = client
        .execute("SELECT pg_advisory_unlock($1)", &[&MIGRATION_LOCK])
        .await
        .map_err(FleetError::pg("releasing the migration lock"));
    let applied = result?;
    unlock?;
    Ok(applied)
}

async fn migrate_locked(client: &mut Client) -> Result<Vec<i32>> {
    client
        .batch_execute(
            "CREATE TABLE IF NOT EXISTS schema_migrations (
                version INTEGER PRIMARY KEY,
                name TEXT NOT NULL,
                checksum BIGINT NOT NULL,
                applied_at TIMESTAMPTZ NOT NULL DEFAULT now()
            )",
        )
        .await
        .map_err(FleetError::pg("creating schema_migrations"))?;
    let rows = client
        .query("SELECT version, name, checksum FROM schema_migrations", &[])
        .await
        .map_err(FleetError::pg("reading schema_migrations"))?;
    let mut done = Vec::new();
    for row in rows {
        let (version, name, sum): (i32, String, i64) = (row.get(0), row.get(1), row.get(2));
        match MIGRATIONS.iter().find(|m| m.version == version) {
            None => {
                return Err(FleetError::Migration(format!(
                    "the database has migration {version} ({name}), which this build does not know: it was migrated by a newer build"
                )));
            }
            Some(m) if checksum(m.sql) != sum => {
                return Err(FleetError::Migration(format!(
                    "migration {version} ({name}) differs from the one applied to the database: released migrations must not be edited"
                )));
            }
            Some(_) => done.push(version),
        }
    }
    let mut applied = Vec::new();
    for m in MIGRATIONS.iter().filter(|m| !done.contains(&m.version)) {
        let what = format!("migration {}", m.name);
        let tx = client.transaction().await.map_err(FleetError::pg(&what))?;
        tx.batch_execute(m.sql)
            .await
            .map_err(FleetError::pg(&what))?;
        tx.execute(
            "INSERT INTO schema_migrations (version, name, checksum) VALUES ($1, $2, $3)",
            &[&m.version, &m.name, &checksum(m.sql)],
        )
        .await
        .map_err(FleetError::pg(&what))?;
        tx.commit().await.map_err(FleetError::pg(&what))?;
        tracing::info!(migration = m.name, "postgres migration applied");
        applied.push(m.version);
    }
    Ok(applied)
}
