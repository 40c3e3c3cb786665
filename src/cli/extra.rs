//! Small commands: `canopy init DIR` (a starter mission project),
//! `canopy faults` (the fault catalogue), `canopy completions SHELL`.

use clap::{Args, CommandFactory};
use std::path::PathBuf;
use std::process::ExitCode;

/// Write a starter mission project: trees (with the editor modeline), the
/// schema, a world, a scenario and a README.
#[derive(Args, Debug)]
#[command(
    after_help = "Example:\n  canopy init my_mission && cd my_mission && canopy check trees/*.yaml worlds/mall.yaml\n\nExit codes: 0 written, 2 the directory is not empty or cannot be written."
)]
pub struct InitCmd {
    /// The new project's directory (created; must be empty if it exists).
    pub dir: PathBuf,
}

pub fn init(cmd: InitCmd) -> ExitCode {
    match crate::shipped::init(&cmd.dir) {
        Ok(files) => {
            for f in files {
                println!("wrote {}", cmd.dir.join(f).display());
            }
            println!(
                "next: cd {} && canopy run --tree trees/shopping_mission.yaml --world worlds/mall.yaml",
                cmd.dir.display()
            );
            ExitCode::SUCCESS
        }
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::from(2)
        }
    }
}

/// The faults `--fault NAME=VALUE` and a world file's `faults:` take.
pub fn fault_table() -> String {
    let mut out = String::from("Faults (--fault NAME=VALUE, repeatable; all off by default):\n");
    for (name, range, doc) in canopy_sim::faults::FAULT_CATALOGUE {
        out.push_str(&format!("  {name:<15} {range:<10} {doc}\n"));
    }
    out
}

/// List the simulator's fault knobs with their value ranges.
#[derive(Args, Debug)]
#[command(
    after_help = "Example:\n  canopy faults\n  canopy run --fault tag_dropout=0.3 --fault stuck=4\n\nExit codes: 0."
)]
pub struct FaultsCmd {}

pub fn faults(_cmd: FaultsCmd) -> ExitCode {
    print!("{}", fault_table());
    ExitCode::SUCCESS
}

/// Print a shell completion script.
#[derive(Args, Debug)]
#[command(
    after_help = "Examples:\n  canopy completions bash > ~/.local/share/bash-completion/completions/canopy\n  canopy completions zsh > ~/.zfunc/_canopy\n  canopy completions fish > ~/.config/fish/completions/canopy.fish\n\nExit codes: 0."
)]
pub struct CompletionsCmd {
    /// The shell.
    #[arg(value_enum)]
    pub shell: clap_complete::Shell,
}

pub fn completions(cmd: CompletionsCmd) -> ExitCode {
    let mut c = super::Cli::command();
    clap_complete::generate(cmd.shell, &mut c, "canopy", &mut std::io::stdout());
    ExitCode::SUCCESS
}
