//! How much memory the file decoders take for hostile files: the process's peak virtual size
//! (`VmPeak`, which counts a large allocation even before its pages are touched) grows by no
//! more than the input can fill. The peak only grows, so the checks run in increasing order of
//! the memory they may take. One test in its own binary, so that no other test allocates
//! meanwhile.

#![allow(clippy::unwrap_used, reason = "test code: a failed unwrap is a failed test")]
#![cfg(target_os = "linux")]

mod hostile;

use hostile::{hand_made_file, payload_with_dims, tiny, write_gzip_bomb};
use rememnav_sim::EpisodeSet;
use rememnav_sim::episodes::MAX_EPISODE_FILE_BYTES;
use rememnav_sim::format::{MAX_PAYLOAD_BYTES, decode_payload, decode_scene, file_from_payload};

/// A virtual memory size of the process from `/proc/self/status` (`VmPeak` or `VmSize`), bytes.
fn vm_bytes(key: &str) -> u64 {
    let status = std::fs::read_to_string("/proc/self/status").unwrap();
    let line = status.lines().find(|l| l.starts_with(key)).unwrap();
    let kib: u64 = line.split_whitespace().nth(1).unwrap().parse().unwrap();
    kib * 1024
}

/// How far `f` raises the process's peak virtual size. A block that `f` allocates shows only
/// where it goes past the earlier peak, which is why the checks come in increasing size and each
/// bound is far below what the bug it guards against would allocate.
fn peak_growth<T>(f: impl FnOnce() -> T) -> (T, u64) {
    let before = vm_bytes("VmPeak:");
    let out = f();
    (out, vm_bytes("VmPeak:").saturating_sub(before))
}

const MIB: u64 = 1 << 20;

#[test]
fn hostile_files_take_no_more_memory_than_they_can_fill() {
    // The allocator reserves its per-thread arena (64 MiB of address space) on the thread's first
    // allocations: that happens here, before measuring.
    let valid = rememnav_sim::format::encode_scene(&tiny()).unwrap();
    assert_eq!(decode_scene(&valid).unwrap(), tiny());
    // A 100-byte file claiming the largest payload allowed (1.6 GB), and a 60 MB file claiming
    // it: a buffer of the declared size allocated up front would be 1.6 GB.
    for compressed_len in [60, 60 << 20] {
        let file = hand_made_file(MAX_PAYLOAD_BYTES, &vec![0u8; compressed_len]);
        let (result, growth) = peak_growth(|| decode_scene(&file));
        assert!(result.is_err());
        assert!(growth < 16 * MIB, "{compressed_len}: the peak grew by {growth} bytes");
    }
    // A table claiming the largest grid (2^28 cells, 512 MiB) with runs covering 10 cells.
    let payload = payload_with_dims(&tiny(), [8192, 8192, 4], &[(0, 10)]);
    let file = file_from_payload(&payload).unwrap();
    let (result, growth) = peak_growth(|| decode_scene(&file));
    assert!(result.is_err());
    assert!(growth < 16 * MIB, "the peak grew by {growth} bytes");
    // A 10 GB gzip bomb: the decompressed buffer stops one byte past the limit (256 MiB), where
    // growing by doubling would reach 512 MiB.
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("bomb.json.gz");
    write_gzip_bomb(&path, 10);
    let (result, growth) = peak_growth(|| EpisodeSet::load(&path));
    assert!(result.is_err());
    assert!(growth < MAX_EPISODE_FILE_BYTES + 64 * MIB, "the peak grew by {growth} bytes");

    // The same grid with runs that do cover it is a valid (empty) scene of that size.
    let payload = payload_with_dims(&tiny(), [8192, 8192, 4], &[(0, 1 << 28)]);
    let (result, growth) = peak_growth(|| decode_payload(&payload).map(|s| s.grid().dims()));
    assert_eq!(result.unwrap(), [8192, 8192, 4]);
    // Past the gzip buffer's peak, and the measurement sees it.
    assert!(growth > 128 * MIB && growth < 600 * MIB, "the peak grew by {growth} bytes");
}
