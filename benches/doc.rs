//! `cargo bench --bench doc -- [ARGS]`: the same benchmark as `rioc bench doc` (see
//! `rioc::bench::doc`), runnable without the binary, e.g.
//! `cargo bench --bench doc -- --nodes 25,50 --repeat 10 --backend auto,faer_ldlt`.

use clap::Parser;
use rioc::bench::doc::{run, DocBenchArgs};

#[derive(Parser)]
struct Cli {
    #[command(flatten)]
    args: DocBenchArgs,
    /// Passed by `cargo bench`; ignored.
    #[arg(long, hide = true)]
    bench: bool,
}

fn main() -> anyhow::Result<()> {
    let cli = Cli::parse();
    run(&cli.args)
}
