//! `clutch-zenoh-server`: parse, open, serve until SIGINT or SIGTERM.

use clap::Parser;
use tracing_subscriber::EnvFilter;
use zenoh_bridge::args::Args;
use zenoh_bridge::Server;

fn main() {
    let args = Args::parse();
    let filter = EnvFilter::try_from_default_env()
        .or_else(|_| EnvFilter::try_new(&args.log))
        .unwrap_or_else(|_| EnvFilter::new("info"));
    tracing_subscriber::fmt()
        .with_env_filter(filter)
        .with_writer(std::io::stderr)
        .init();
    let fail = |msg: String| -> ! {
        eprintln!("clutch-zenoh-server: {msg}");
        std::process::exit(2)
    };
    let config = args.zenoh_config().unwrap_or_else(|e| fail(e));
    let options = args.options().unwrap_or_else(|e| fail(e));
    let server = Server::start(config, options).unwrap_or_else(|e| fail(e.to_string()));
    wait_for_signal();
    tracing::info!("signal received, shutting down");
    server.shutdown();
}

fn wait_for_signal() {
    let rt = tokio::runtime::Builder::new_current_thread()
        .enable_all()
        .build()
        .expect("signal runtime");
    rt.block_on(async {
        let mut term = tokio::signal::unix::signal(tokio::signal::unix::SignalKind::terminate())
            .expect("SIGTERM handler");
        tokio::select! {
            _ = tokio::signal::ctrl_c() => {}
            _ = term.recv() => {}
        }
    });
}
