//! The `vibrobox` command line: parse, dispatch to [`cli`], print the error chain and exit 2
//! (or 130 / 143 after SIGINT / SIGTERM: [`cli::interrupt`]).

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
    cli::interrupt::ignore_file_size_signal();
    let cli = cli::Cli::parse();
    let result = cli.run();
    // A run stopped by SIGINT or SIGTERM exits 128 + the signal, as shells expect, after it
    // has finished its file and printed what it measured.
    let interrupted = cli::interrupt::status();
    if let Err(e) = result {
        eprintln!("error: {}", vibrobox::error_chain(e.as_ref()));
        std::process::exit(interrupted.unwrap_or(2));
    }
    if let Some(code) = interrupted {
        std::process::exit(code);
    }
}
