//! The fleet's PostgreSQL for the dashboard: one pipelined tokio-postgres client shared by
//! every request, replaced by a new connection when the old one has closed (the server
//! restarted, the network dropped).

use std::sync::Arc;

use tokio::sync::Mutex;
use tokio_postgres::Client;

use crate::error::Result;

/// The shared client.
pub struct Db {
    conn_str: String,
    client: Mutex<Option<Arc<Client>>>,
}

impl Db {
    /// Connects and applies the fleet's migrations (the dashboard's tables among them).
    pub async fn open(conn_str: &str) -> Result<Self> {
        let mut c = driveby_fleet::pg::connect(conn_str).await?;
        driveby_fleet::pg::migrate(&mut c).await?;
        Ok(Self {
            conn_str: conn_str.to_owned(),
            client: Mutex::new(Some(Arc::new(c))),
        })
    }

    /// The client, reconnecting first if the connection has closed.
    pub async fn client(&self) -> Result<Arc<Client>> {
        let mut slot = self.client.lock().await;
        if let Some(c) = slot.as_ref().filter(|c| !c.is_closed()) {
            return Ok(Arc::clone(c));
        }
        let c = Arc::new(driveby_fleet::pg::connect(&self.conn_str).await?);
        *slot = Some(Arc::clone(&c));
        Ok(c)
    }
}
