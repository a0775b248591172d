//! One vector env sharded over two servers, stepped in parallel, equals one local env of all
//! its envs bit for bit: shard `k` holds envs `a_k..` with their own random streams.

use crate::common::*;
use serde_json::json;
use zenoh_bridge::client::{shard_sizes, ShardedEnv};
use zenoh_bridge::ServerOptions;

#[test]
fn one_vector_env_over_two_servers_equals_one_local_env() {
    let (p1, p2) = (free_port(), free_port());
    let s1 = start_server(p1, "shard-a", ServerOptions::default());
    let s2 = start_server(p2, "shard-b", ServerOptions::default());
    let (c1, c2) = (client(p1), client(p2));
    let cfg = json!({
        "time_limit": 0.04,
        "autoreset": "same_step",
        "action_mode": "residual",
        "randomization": {"engine_torque": [40.0, 120.0]},
        "sensors": {"speed_noise": 0.5},
        "threads": 1,
    });
    let (n, seed) = (7, 21);
    let servers = [(&c1, "shard-a"), (&c2, "shard-b")];
    let mut env = ShardedEnv::open(&servers, n, seed, cfg.clone()).unwrap();
    assert_eq!((s1.session_count(), s2.session_count()), (1, 1));
    assert_eq!(shard_sizes(n, 2), vec![4, 3]);
    assert_eq!(env.shards()[1].num_envs(), 3);
    let mut whole = local(&cfg, n, seed);
    // Even without a reseeding reset, the shards start as the envs of the whole vector.
    let obs = env.reset(None, None).unwrap();
    assert_eq!(obs, whole.reset(None, None).unwrap(), "first reset");
    let mut episodes = 0;
    for k in 0..150 {
        if k == 60 {
            let obs = env.reset(Some(5), None).unwrap();
            assert_eq!(obs, whole.reset(Some(5), None).unwrap(), "reset");
        }
        if k == 100 {
            let mask: Vec<bool> = (0..n).map(|i| i % 3 == 0).collect();
            let obs = env.reset(Some(8), Some(&mask)).unwrap();
            assert_eq!(
                obs,
                whole.reset(Some(8), Some(&mask)).unwrap(),
                "masked reset"
            );
        }
        let a = actions(k, n, 3);
        let r = env.step(&a).unwrap();
        whole.step(&a).unwrap();
        assert_same_step(&r, &whole, &format!("sharded step {k}"));
        episodes += r.infos["episodes"].as_array().map_or(0, Vec::len);
    }
    assert!(episodes >= n, "episodes ended on both shards");
    env.close().unwrap();
    assert_eq!((s1.session_count(), s2.session_count()), (0, 0));
}
