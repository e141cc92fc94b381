//! Creating accounts: from the command line (`driveby fleet web --add-user`, the first admin)
//! and from the admin page. Names are 1-64 letters, digits, `.`, `-` and `_`; passwords at
//! least 12 characters. Every change is written to the audit trail.

use tokio_postgres::Client;

use crate::auth::{Role, hash_password};
use crate::error::{Result, WebError};

/// Checks a user name.
pub fn check_username(name: &str) -> Result<()> {
    let ok = !name.is_empty()
        && name.len() <= 64
        && name
            .bytes()
            .all(|b| b.is_ascii_alphanumeric() || matches!(b, b'.' | b'-' | b'_'));
    if ok {
        Ok(())
    } else {
        Err(WebError::invalid(
            format!("user name {name:?}"),
            "1 to 64 letters, digits, '.', '-' and '_'",
        ))
    }
}

/// Checks a password's length.
pub fn check_password(password: &str) -> Result<()> {
    if password.chars().count() >= 12 {
        Ok(())
    } else {
        Err(WebError::invalid("password", "at least 12 characters"))
    }
}

/// Creates an account (or, with `replace`, sets an existing one's fleet, role and password);
/// `actor` is recorded in the audit trail. Returns the account's id.
pub async fn add_user(
    pg: &Client,
    actor: &str,
    fleet: &str,
    username: &str,
    role: Role,
    password: &str,
    replace: bool,
) -> Result<i64> {
    check_username(username)?;
    check_password(password)?;
    if !driveby_fleet::subjects::valid_token(fleet) {
        return Err(WebError::invalid(
            format!("fleet {fleet:?}"),
            "1 to 64 ASCII letters, digits, - and _",
        ));
    }
    let pw = password.to_owned();
    let phc = tokio::task::spawn_blocking(move || hash_password(&pw))
        .await
        .map_err(|e| WebError::Hash(e.to_string()))??;
    let sql = if replace {
        "INSERT INTO web_users (fleet, username, role, password_hash) VALUES ($1, $2, $3, $4)
         ON CONFLICT (username) DO UPDATE SET fleet = $1, role = $3, password_hash = $4,
         disabled = false RETURNING id"
    } else {
        "INSERT INTO web_users (fleet, username, role, password_hash) VALUES ($1, $2, $3, $4)
         ON CONFLICT (username) DO NOTHING RETURNING id"
    };
    let row = pg
        .query_opt(sql, &[&fleet, &username, &role.name(), &phc])
        .await
        .map_err(WebError::pg(format!("creating account {username}")))?;
    let Some(row) = row else {
        return Err(WebError::invalid(
            format!("user name {username:?}"),
            "already taken",
        ));
    };
    let id: i64 = row.get(0);
    // The sessions of a replaced account end: its password or role changed.
    pg.execute("DELETE FROM web_sessions WHERE user_id = $1", &[&id])
        .await
        .map_err(WebError::pg("ending the account's sessions"))?;
    pg.execute(
        "INSERT INTO web_audit (fleet, actor, action, detail) VALUES ($1, $2, 'account', $3)",
        &[
            &fleet,
            &actor,
            &format!("{username} set to role {}", role.name()),
        ],
    )
    .await
    .map_err(WebError::pg("writing the audit trail"))?;
    Ok(id)
}

/// [`add_user`] from the command line, on a runtime of its own: connects, migrates, creates.
pub fn add_user_blocking(
    postgres: &str,
    fleet: &str,
    username: &str,
    role: Role,
    password: &str,
    replace: bool,
) -> Result<i64> {
    crate::server::runtime()?.block_on(async {
        let mut c = driveby_fleet::pg::connect(postgres).await?;
        driveby_fleet::pg::migrate(&mut c).await?;
        add_user(&c, "command line", fleet, username, role, password, replace).await
    })
}
