//! User/password authentication and access control from a Zenoh JSON5 config file
//! (`--config` of the server binary): a client without credentials, or with a wrong
//! password, cannot connect; an authenticated user that the access-control policy does not
//! cover reaches no server; the authorised user is served.

use crate::common::*;
use serde_json::json;
use std::time::Duration;
use zenoh_bridge::client::{client_config, Client};

/// A directory removed on drop.
struct TempDir(std::path::PathBuf);

impl Drop for TempDir {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0);
    }
}

fn server_config(port: u16, credentials: &std::path::Path) -> String {
    format!(
        r#"{{
  mode: "peer",
  listen: {{ endpoints: ["tcp/127.0.0.1:{port}"] }},
  scouting: {{ multicast: {{ enabled: false }} }},
  transport: {{ auth: {{ usrpwd: {{ dictionary_file: "{}" }} }} }},
  access_control: {{
    enabled: true,
    default_permission: "deny",
    rules: [{{
      id: "clutch",
      messages: ["query", "reply", "liveliness_token", "liveliness_query", "declare_liveliness_subscriber"],
      flows: ["ingress", "egress"],
      permission: "allow",
      key_exprs: ["clutch/**"],
    }}],
    subjects: [{{ id: "agents", usernames: ["agent"] }}],
    policies: [{{ rules: ["clutch"], subjects: ["agents"] }}],
  }},
}}"#,
        credentials.display()
    )
}

fn login(port: u16, user: Option<(&str, &str)>) -> Result<Client, String> {
    let ep = endpoint(port);
    let mut cfg = client_config(&[&ep]);
    if let Some((u, p)) = user {
        cfg.insert_json5("transport/auth/usrpwd/user", &format!("\"{u}\""))
            .unwrap();
        cfg.insert_json5("transport/auth/usrpwd/password", &format!("\"{p}\""))
            .unwrap();
    }
    Client::new(cfg, "clutch", Duration::from_secs(2)).map_err(|e| e.to_string())
}

/// Whether `client` gets an env session stepped on the server `guarded`.
fn can_step(client: &Client) -> Result<(), String> {
    let mut env = client
        .open("guarded", 2, 0, json!({}))
        .map_err(|e| e.to_string())?;
    env.reset(None, None).map_err(|e| e.to_string())?;
    env.step(&[0.0, 0.0]).map_err(|e| e.to_string())?;
    env.close().map_err(|e| e.to_string())
}

#[test]
fn unauthenticated_and_unauthorised_clients_are_refused() {
    let port = free_port();
    let dir =
        TempDir(std::env::temp_dir().join(format!("clutch-auth-{}-{port}", std::process::id())));
    std::fs::create_dir_all(&dir.0).unwrap();
    let creds = dir.0.join("credentials.txt");
    std::fs::write(&creds, "agent:agent-secret\nintruder:intruder-secret\n").unwrap();
    let config = dir.0.join("server.json5");
    std::fs::write(&config, server_config(port, &creds)).unwrap();
    let config = config.to_string_lossy().to_string();
    let _server = ServerProcess::start(
        port,
        &["--config", &config, "--name", "guarded", "--log", "warn"],
    );

    // No credentials, or a wrong password: the Zenoh handshake fails, the client cannot open.
    let e = login(port, None).map(|_| ()).unwrap_err();
    assert!(e.contains("Unable to connect"), "{e}");
    let e = login(port, Some(("agent", "guess")))
        .map(|_| ())
        .unwrap_err();
    assert!(e.contains("Unable to connect"), "{e}");
    // Authenticated, but outside the access-control policy: its queries reach no server.
    let intruder = login(port, Some(("intruder", "intruder-secret"))).expect("authenticated");
    let e = can_step(&intruder).unwrap_err();
    assert!(e.contains("no server answered"), "{e}");
    // The authorised user.
    let agent = login(port, Some(("agent", "agent-secret"))).expect("the agent logs in");
    assert_eq!(
        agent.wait_for_server(Duration::from_secs(10)).unwrap(),
        "guarded"
    );
    can_step(&agent).expect("the agent is served");
}
