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

/// The access-control example of SECURITY.md: agents query, subscribe to liveliness and
/// declare their own session tokens, but may not declare queryables nor `alive` tokens.
fn acl_config(port: u16, credentials: &std::path::Path) -> String {
    format!(
        r#"{{
  mode: "peer",
  listen: {{ endpoints: ["tcp/127.0.0.1:{port}"] }},
  scouting: {{ multicast: {{ enabled: false }} }},
  transport: {{ auth: {{ usrpwd: {{ dictionary_file: "{}" }} }} }},
  access_control: {{
    enabled: true,
    default_permission: "deny",
    rules: [
      {{ id: "agent-queries", permission: "allow", flows: ["egress", "ingress"],
         messages: ["query", "reply", "liveliness_query", "declare_liveliness_subscriber"],
         key_exprs: ["clutch/**"] }},
      {{ id: "agent-sees-tokens", permission: "allow", flows: ["egress"],
         messages: ["liveliness_token"], key_exprs: ["clutch/**"] }},
      {{ id: "agent-session-tokens", permission: "allow", flows: ["ingress"],
         messages: ["liveliness_token"], key_exprs: ["clutch/*/*/client"] }},
    ],
    subjects: [{{ id: "agents", usernames: ["agent", "mallory"] }}],
    policies: [{{ rules: ["agent-queries", "agent-sees-tokens", "agent-session-tokens"],
                  subjects: ["agents"] }}],
  }},
}}"#,
        credentials.display()
    )
}

#[test]
fn access_control_stops_agents_from_serving_or_planting_tokens() {
    use std::sync::{Arc, Mutex};
    use zenoh::Wait;
    let port = free_port();
    let dir =
        TempDir(std::env::temp_dir().join(format!("clutch-acl-{}-{port}", std::process::id())));
    std::fs::create_dir_all(&dir.0).unwrap();
    let creds = dir.0.join("credentials.txt");
    std::fs::write(&creds, "agent:agent-secret\nmallory:mallory-secret\n").unwrap();
    let config = dir.0.join("server.json5");
    std::fs::write(&config, acl_config(port, &creds)).unwrap();
    let config = config.to_string_lossy().to_string();
    let _server = ServerProcess::start(
        port,
        &["--config", &config, "--name", "guarded", "--log", "warn"],
    );
    // Mallory, an authenticated agent, tries to sniff every request and to plant a server.
    let mallory = login(port, Some(("mallory", "mallory-secret"))).expect("mallory logs in");
    let z = mallory.zenoh_session();
    let seen = Arc::new(Mutex::new(0usize));
    let count = seen.clone();
    let _sniffer = z
        .declare_queryable("clutch/**")
        .callback(move |_q| *count.lock().unwrap() += 1)
        .wait()
        .unwrap();
    let _fake = z
        .liveliness()
        .declare_token("clutch/aaa/alive")
        .wait()
        .unwrap();
    std::thread::sleep(Duration::from_millis(500));
    // The other agent sees only the real server and is served; nothing reaches Mallory.
    let agent = login(port, Some(("agent", "agent-secret"))).expect("the agent logs in");
    let tokens: Vec<String> = agent
        .zenoh_session()
        .liveliness()
        .get("clutch/*/alive")
        .timeout(Duration::from_secs(1))
        .wait()
        .unwrap()
        .iter()
        .filter_map(|r| r.result().ok().map(|s| s.key_expr().as_str().to_string()))
        .collect();
    assert_eq!(tokens, vec!["clutch/guarded/alive".to_string()]);
    assert_eq!(
        agent.wait_for_server(Duration::from_secs(10)).unwrap(),
        "guarded"
    );
    can_step(&agent).expect("the agent is served");
    assert_eq!(*seen.lock().unwrap(), 0, "the sniffer received no query");
    // Mallory can still use sessions of her own.
    can_step(&mallory).expect("an agent's own session");
}

/// Runs `openssl` with `args` in `dir`.
fn openssl(dir: &std::path::Path, args: &[&str]) {
    let out = std::process::Command::new("openssl")
        .args(args)
        .current_dir(dir)
        .output()
        .expect("openssl runs");
    assert!(
        out.status.success(),
        "openssl {args:?}: {}",
        String::from_utf8_lossy(&out.stderr)
    );
}

/// A CA, a server certificate for `localhost` and a client certificate `agent`, signed by
/// it, in `dir` (`ca.pem`, `server.{pem,key}`, `client.{pem,key}`).
fn make_certificates(dir: &std::path::Path) {
    let ec = [
        "-newkey",
        "ec",
        "-pkeyopt",
        "ec_paramgen_curve:prime256v1",
        "-nodes",
    ];
    let mut ca = vec!["req", "-x509"];
    ca.extend(ec);
    ca.extend(["-keyout", "ca.key", "-out", "ca.pem", "-days", "2"]);
    ca.extend(["-subj", "/CN=clutch-test-ca"]);
    openssl(dir, &ca);
    for (name, cn, ext) in [
        (
            "server",
            "localhost",
            "subjectAltName=DNS:localhost\nextendedKeyUsage=serverAuth\n",
        ),
        ("client", "agent", "extendedKeyUsage=clientAuth\n"),
    ] {
        std::fs::write(dir.join(format!("{name}.ext")), ext).unwrap();
        let (key, csr, pem) = (
            format!("{name}.key"),
            format!("{name}.csr"),
            format!("{name}.pem"),
        );
        let subj = format!("/CN={cn}");
        let mut req = vec!["req"];
        req.extend(ec);
        req.extend(["-keyout", &key, "-out", &csr, "-subj", &subj]);
        openssl(dir, &req);
        let ext = format!("{name}.ext");
        openssl(
            dir,
            &[
                "x509",
                "-req",
                "-in",
                &csr,
                "-CA",
                "ca.pem",
                "-CAkey",
                "ca.key",
                "-CAcreateserial",
                "-out",
                &pem,
                "-days",
                "2",
                "-extfile",
                &ext,
            ],
        );
    }
}

#[test]
fn mutual_tls_admits_only_clients_with_a_certificate() {
    if std::process::Command::new("openssl")
        .arg("version")
        .output()
        .is_err()
    {
        eprintln!("skipped: no openssl");
        return;
    }
    let port = free_port();
    let dir =
        TempDir(std::env::temp_dir().join(format!("clutch-mtls-{}-{port}", std::process::id())));
    std::fs::create_dir_all(&dir.0).unwrap();
    make_certificates(&dir.0);
    let p = |f: &str| dir.0.join(f).to_string_lossy().to_string();
    let config = dir.0.join("server.json5");
    std::fs::write(
        &config,
        format!(
            r#"{{
  mode: "peer",
  listen: {{ endpoints: ["tls/localhost:{port}"] }},
  scouting: {{ multicast: {{ enabled: false }} }},
  transport: {{ link: {{ tls: {{
    listen_private_key: "{}", listen_certificate: "{}",
    root_ca_certificate: "{}", enable_mtls: true,
  }} }} }},
}}"#,
            p("server.key"),
            p("server.pem"),
            p("ca.pem")
        ),
    )
    .unwrap();
    let config = config.to_string_lossy().to_string();
    let _server = ServerProcess::start(
        port,
        &["--config", &config, "--name", "tls", "--log", "warn"],
    );
    let ep = format!("tls/localhost:{port}");
    let tls_client = |with_cert: bool| {
        let mut cfg = client_config(&[&ep]);
        let set = |cfg: &mut zenoh::Config, k: &str, v: &str| {
            cfg.insert_json5(k, &format!("\"{v}\"")).unwrap();
        };
        set(
            &mut cfg,
            "transport/link/tls/root_ca_certificate",
            &p("ca.pem"),
        );
        if with_cert {
            // Zenoh's TLS client sends its certificate only with `enable_mtls` set on the
            // client too (zenoh-link-tls `TlsClientConfig::new`: `with_client_auth_cert`
            // only then, else `with_no_client_auth` and the server ends the handshake).
            cfg.insert_json5("transport/link/tls/enable_mtls", "true")
                .unwrap();
            set(
                &mut cfg,
                "transport/link/tls/connect_private_key",
                &p("client.key"),
            );
            set(
                &mut cfg,
                "transport/link/tls/connect_certificate",
                &p("client.pem"),
            );
        }
        Client::new(cfg, "clutch", Duration::from_secs(3)).map_err(|e| e.to_string())
    };
    let e = tls_client(false).map(|_| ()).unwrap_err();
    assert!(e.contains("Unable to connect"), "{e}");
    let agent = tls_client(true).expect("a client with a certificate connects");
    assert_eq!(
        agent.wait_for_server(Duration::from_secs(10)).unwrap(),
        "tls"
    );
    let mut env = agent.open("tls", 2, 0, json!({})).unwrap();
    env.reset(None, None).unwrap();
    env.step(&[0.0, 0.0]).unwrap();
    env.close().unwrap();
}
