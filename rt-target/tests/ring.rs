//! The SPSC ring: full means a counted drop, never a wait; order is kept across threads.

use rt_target::rt::ring;

#[test]
fn a_full_ring_drops_and_counts_without_blocking() {
    let (mut tx, mut rx) = ring::<u64>(8);
    assert_eq!(tx.capacity(), 8);
    for i in 0..8 {
        assert!(tx.push(i));
    }
    for i in 8..20 {
        assert!(!tx.push(i), "full: refused at once");
    }
    assert_eq!((tx.dropped(), rx.dropped()), (12, 12));
    assert_eq!(rx.pushed(), 8);
    let got: Vec<u64> = std::iter::from_fn(|| rx.pop()).collect();
    assert_eq!(got, (0..8).collect::<Vec<_>>(), "the oldest kept, in order");
    assert!(rx.pop().is_none());
    assert!(tx.push(99));
    assert_eq!(rx.pop(), Some(99));
}

#[test]
fn values_cross_threads_in_order_and_pushed_plus_dropped_is_everything() {
    const N: u64 = 200_000;
    let (mut tx, mut rx) = ring::<[u64; 4]>(64);
    let producer = std::thread::spawn(move || {
        let mut refused = 0;
        for i in 0..N {
            if !tx.push([i, i * 2, i * 3, !i]) {
                refused += 1;
            }
        }
        (refused, tx.dropped())
    });
    let mut last = None;
    let mut received = 0u64;
    loop {
        match rx.pop() {
            Some(v) => {
                assert_eq!(v, [v[0], v[0] * 2, v[0] * 3, !v[0]], "a torn value");
                assert!(last.is_none_or(|l| v[0] > l), "out of order");
                last = Some(v[0]);
                received += 1;
            }
            None if producer.is_finished() && rx.pushed() == received => break,
            None => std::hint::spin_loop(),
        }
    }
    let (refused, dropped) = producer.join().unwrap();
    assert_eq!(refused, dropped);
    assert_eq!(received + dropped, N);
}
