//! The `vibrobox` command line: parse, dispatch to [`cli`], print the error chain and exit 2.

use clap::Parser;

mod cli;

fn main() {
    // SAFETY: called first thing in main, before any thread exists; restoring the default
    // disposition of SIGPIPE is what C programs get, so a closed pipe ends the process quietly
    // (Rust's runtime sets it to ignore, which turns `| head` into a panic on the next print).
    #[cfg(unix)]
    unsafe {
        libc::signal(libc::SIGPIPE, libc::SIG_DFL);
    }
    let cli = cli::Cli::parse();
    let result = cli.run();
    if let Err(e) = result {
        eprintln!("error: {}", vibrobox::error_chain(e.as_ref()));
        std::process::exit(2);
    }
}
