//! The fleet's migrations against a real PostgreSQL: they apply once (a second run applies
//! nothing), and the contract tables of 0002 hold what their comments promise: states out of
//! the four are refused, one open alarm per bridge, one open flag per trailer, and the
//! bridge_states view shows a bridge's latest evaluation.

mod common;

use common::Postgres;

#[tokio::test]
async fn migrations_apply_once_and_the_contract_tables_hold_their_rules() {
    let pg = Postgres::start("migrations");
    let mut c = driveby_fleet::pg::connect(&pg.conn_str())
        .await
        .expect("connect");
    let applied = driveby_fleet::pg::migrate(&mut c).await.expect("migrate");
    let all: Vec<i32> = driveby_fleet::pg::MIGRATIONS
        .iter()
        .map(|m| m.version)
        .collect();
    assert_eq!(applied, all);
    assert!(all.contains(&2));
    assert!(all.windows(2).all(|w| w[0] < w[1]), "versions ascend");
    assert_eq!(
        driveby_fleet::pg::migrate(&mut c).await.expect("again"),
        Vec::<i32>::new()
    );

    let eval = "INSERT INTO bridge_evaluations (fleet, bridge_id, t_ns, statistic, p_value,
        threshold, warning_threshold, state, n_trailers, n_trailers_seen, n_trailers_flagged,
        n_crossings) VALUES ('acme', $1, $2, 1.0, 0.16, 3.6, 1.64, $3, 2, 2, 0, 140)
        RETURNING id";
    let bad = c.query_one(eval, &[&"b1", &1_i64, &"broken"]).await;
    assert!(bad.is_err(), "a state outside the four is refused");
    let e1: i64 = c
        .query_one(eval, &[&"b1", &1_i64, &"normal"])
        .await
        .expect("evaluation")
        .get(0);
    let e2: i64 = c
        .query_one(eval, &[&"b1", &2_i64, &"alarm"])
        .await
        .expect("evaluation")
        .get(0);
    assert!(e2 > e1);
    let row = c
        .query_one(
            "SELECT evaluation_id, state FROM bridge_states WHERE bridge_id = 'b1'",
            &[],
        )
        .await
        .expect("state");
    assert_eq!(
        (row.get::<_, i64>(0), row.get::<_, String>(1)),
        (e2, "alarm".into())
    );

    let alarm = "INSERT INTO alarms (fleet, bridge_id, evaluation_id, statistic, threshold, t_ns)
        VALUES ('acme', 'b1', $1, 4.0, 3.6, 2)";
    c.execute(alarm, &[&e2]).await.expect("first open alarm");
    assert!(
        c.execute(alarm, &[&e2]).await.is_err(),
        "a second open alarm of the same bridge is refused"
    );
    let flag = "INSERT INTO trailer_flags (fleet, trailer, reason, detail)
        VALUES ('acme', 't1', 'moved alone', '{\"bridges\": 3}'::jsonb)";
    c.execute(flag, &[]).await.expect("first open flag");
    assert!(
        c.execute(flag, &[]).await.is_err(),
        "one open flag per trailer"
    );
    c.execute("UPDATE trailer_flags SET cleared_at = now()", &[])
        .await
        .expect("clear");
    c.execute(flag, &[]).await.expect("a new flag once cleared");
}
