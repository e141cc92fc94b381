-- 0011: indexes the dashboard's bridges page needs on a big fleet: each bridge's latest
-- crossing by a walk of (fleet, bridge_id, t_enter_ns), and the last 30 days' crossings and
-- trailers per bridge by a range of (fleet, t_enter_ns) that holds bridge and trailer.
-- (0010's crossings_fleet_bridge_time on received_at serves nothing and is dropped.)
-- Released: never edit; add a later migration instead.
DROP INDEX IF EXISTS crossings_fleet_bridge_time;
CREATE INDEX crossings_fleet_bridge_t ON crossings (fleet, bridge_id, t_enter_ns);
CREATE INDEX crossings_fleet_t ON crossings (fleet, t_enter_ns) INCLUDE (bridge_id, trailer);
