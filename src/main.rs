//! The `rioc` command: DOC solves, identification, the ROS 2 node and the replay harness.

use clap::{Parser, Subcommand};

#[derive(Debug, Parser)]
#[command(
    name = "rioc",
    version,
    about = "Riemannian inverse optimal control of arm pointing movements"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Debug, Subcommand)]
enum Command {
    /// Solve one arm pointing DOC and print the optimal movement as JSON.
    Doc(rioc::cli::doc::DocArgs),
    /// Identify the cost weights of one observed movement (CSV t,shoulder,elbow).
    Identify(rioc::cli::identify::IdentifyArgs),
    /// Write a synthetic observed movement (DOC optimum at given weights, optional noise).
    Synth(rioc::cli::synth::SynthArgs),
    /// Benchmarks: `bench doc` (IPM vs IPOPT), `bench ioc` (RIOC vs bilevel).
    #[command(subcommand)]
    Bench(rioc::cli::bench::BenchCommand),
    /// Run the ROS 2 node: joint states in, identified cost weights out.
    Node(rioc::cli::node::NodeArgs),
    /// Replay a recorded bag through the node's pipeline, without ROS.
    Replay(rioc::cli::node::ReplayArgs),
    /// Publish a recorded JointState topic onto DDS at its recorded timing.
    Play(rioc::cli::node::PlayArgs),
    /// Write a synthetic recording (MCAP) of pointing movements, rests and returns.
    SynthBag(rioc::recording::cli::SynthBagArgs),
}

fn main() {
    let cli = Cli::parse();
    let result = match &cli.command {
        Command::Doc(args) => rioc::cli::doc::run(args),
        Command::Identify(args) => rioc::cli::identify::run(args),
        Command::Synth(args) => rioc::cli::synth::run(args),
        Command::Bench(command) => rioc::cli::bench::run_command(command),
        Command::Node(args) => rioc::cli::node::run_node(args),
        Command::Replay(args) => rioc::cli::node::run_replay(args),
        Command::Play(args) => rioc::cli::node::run_play(args),
        Command::SynthBag(args) => rioc::recording::cli::run(args),
    };
    if let Err(e) = result {
        eprintln!("error: {e:#}");
        std::process::exit(2);
    }
}
