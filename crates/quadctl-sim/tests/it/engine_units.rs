//! Units of the engine crate (which has no test build of its own: it would compile the loops
//! a second time): bounded reads, quoting, the recorder's step arithmetic.

use std::path::Path;

use quadctl_engine::record::Recorder;
use quadctl_engine::runner::Observer;
use quadctl_engine::text::*;

#[test]
fn a_device_or_a_large_file_is_refused_without_being_read() {
    // A named pipe without a writer: refused at once (the open blocked forever).
    let fifo = std::env::temp_dir().join(format!("quadctl-fifo-{}", std::process::id()));
    let _ = std::fs::remove_file(&fifo);
    let made = std::process::Command::new("mkfifo").arg(&fifo).status();
    assert!(made.is_ok_and(|s| s.success()), "mkfifo");
    let e = read_bounded(&fifo, 1000).unwrap_err();
    assert!(e.to_string().contains("named pipe"), "{e}");
    std::fs::remove_file(&fifo).unwrap();
    let e = read_bounded(Path::new("/dev/zero"), 1000).unwrap_err();
    assert!(e.to_string().contains("holds more than 1.0 kB"), "{e}");
    let p = std::env::temp_dir().join(format!("quadctl-bounded-{}", std::process::id()));
    std::fs::write(&p, "x".repeat(2001)).unwrap();
    let e = read_bounded(&p, 2000).unwrap_err();
    assert!(e.to_string().contains("the file is 2.0 kB"), "{e}");
    std::fs::write(&p, "é".repeat(10)).unwrap();
    assert_eq!(read_bounded(&p, 20).unwrap(), "é".repeat(10));
    std::fs::write(&p, [0x66, 0xff]).unwrap();
    assert!(
        read_bounded(&p, 20)
            .unwrap_err()
            .to_string()
            .contains("byte 1")
    );
    std::fs::remove_file(&p).unwrap();
}

#[test]
fn quoted_values_are_one_short_line() {
    assert_eq!(quoted("1.5"), "1.5");
    let q = quoted(&"\0".repeat(1000));
    assert!(
        q.starts_with("\0\0") && q.ends_with("… (940 more characters)"),
        "{q}"
    );
    assert_eq!(
        q.chars().count(),
        60 + "… (940 more characters)".chars().count()
    );
}

/// The closed form equals its definition, `ks.any(reads_details)`, over grids, final rows
/// on and off the grid, and ranges of every length and position (empty ones included).
#[test]
fn reads_details_in_a_range_is_reads_details_at_some_step_of_it() {
    for every in [1, 2, 3, 7, 10] {
        for final_k in [None, Some(0), Some(9), Some(20), Some(23)] {
            let r = Recorder::new(every, 0).with_final_step(final_k);
            for start in 0..30 {
                for len in 0..12 {
                    let ks = start..start + len;
                    let want = ks.clone().any(|k| r.reads_details(k));
                    assert_eq!(
                        r.reads_details_in(ks.clone()),
                        want,
                        "{every} {final_k:?} {ks:?}"
                    );
                }
            }
        }
    }
}
