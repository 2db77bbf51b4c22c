//! The `rememnav` command line (a thin `main` over the `rememnav` library).

use std::process::ExitCode;

/// mimalloc keeps freed pages for reuse: every step allocates and frees tens of megabytes of
/// image buffers, and glibc's allocator returns them to the kernel and faults them in again
/// (measured: a third of an evaluation's CPU time went to page faults).
#[global_allocator]
static ALLOCATOR: mimalloc::MiMalloc = mimalloc::MiMalloc;

fn main() -> ExitCode {
    rememnav::main()
}
