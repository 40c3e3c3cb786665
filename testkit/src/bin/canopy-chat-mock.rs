//! A stand-alone scripted chat server for trying `--policy llm` by hand:
//! prints its base URL, then answers order requests with the given counts
//! and decisions with the rule-following oracle; `--bad-every N` makes
//! every N-th request a bad answer. Runs until killed.
//!
//! `cargo run -p canopy-testkit --bin canopy-chat-mock -- --bad-every 2`

use canopy_testkit::oracle::mission_handler;
use canopy_testkit::ChatServer;
use std::process::ExitCode;

fn main() -> ExitCode {
    let mut order =
        r#"{"hamburger": 2, "iced_coffee": 0, "hot_coffee": 0, "medicine": 1}"#.to_owned();
    let mut bad_every = 0usize;
    let mut args = std::env::args().skip(1);
    while let Some(a) = args.next() {
        match (a.as_str(), args.next()) {
            ("--order", Some(v)) => order = v,
            ("--bad-every", Some(v)) => match v.parse() {
                Ok(n) => bad_every = n,
                Err(_) => {
                    eprintln!("error: --bad-every wants a number, got {v:?}");
                    return ExitCode::from(2);
                }
            },
            _ => {
                eprintln!("usage: canopy-chat-mock [--order JSON] [--bad-every N]");
                return ExitCode::from(2);
            }
        }
    }
    let server = ChatServer::with_handler(mission_handler(order, move |n| {
        bad_every > 0 && n % bad_every == bad_every - 1
    }));
    println!("{}", server.base_url());
    loop {
        std::thread::park();
    }
}
