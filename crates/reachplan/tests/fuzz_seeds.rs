//! Every committed fuzz seed, and every crash input the fuzzers found (kept as seeds once fixed),
//! through the fuzz harness of its parser on the stable toolchain: no panic, the harness's checks
//! on accepted inputs hold, and a seed named `bad-*` is rejected while any other is accepted.

use std::path::Path;

#[path = "../../../fuzz/src/lib.rs"]
mod harness;

#[test]
fn every_fuzz_seed_goes_through_its_parser_without_panicking() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../fuzz/seeds");
    let mut total = 0;
    for (target, run) in harness::HARNESSES {
        let dir = root.join(target);
        let mut files: Vec<_> = std::fs::read_dir(&dir)
            .unwrap_or_else(|e| panic!("{}: {e}", dir.display()))
            .map(|e| e.unwrap().path())
            .collect();
        files.sort();
        assert!(files.len() >= 4, "{target}: only {} seeds", files.len());
        let (mut good, mut bad) = (0, 0);
        for f in files {
            let data = std::fs::read(&f).unwrap();
            let accepted = std::panic::catch_unwind(|| run(&data))
                .unwrap_or_else(|_| panic!("{}: the {target} harness panicked", f.display()));
            let name = f.file_name().unwrap().to_string_lossy();
            if name.starts_with("bad-") {
                assert!(!accepted, "{}: accepted, but named as a bad input", f.display());
                bad += 1;
            } else {
                assert!(accepted, "{}: rejected, but named as a good input", f.display());
                good += 1;
            }
        }
        assert!(good >= 2 && bad >= 2, "{target}: {good} good and {bad} bad seeds; want two of each");
        total += good + bad;
    }
    assert!(total >= 44, "{total} seeds");
}
