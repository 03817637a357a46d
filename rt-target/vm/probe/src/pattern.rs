//! The frames the probe sends: each one is a pure function of its sequence number, so the
//! receiver can check order and content without any shared state with the sender.

use socketcan::{CanAnyFrame, CanFdFrame, CanFrame, EmbeddedFrame, ExtendedId, Id, StandardId};

/// Highest standard (11-bit) CAN identifier.
const MAX_STANDARD_ID: u32 = 0x7ff;

/// Identifier of frame `seq`: walks the whole 11-bit range (7 is prime to 0x800).
fn classic_id(seq: u32) -> StandardId {
    let raw = (seq.wrapping_mul(7) & MAX_STANDARD_ID) as u16;
    StandardId::new(raw).expect("masked to 11 bits")
}

/// Payload of frame `seq`: 2..=8 bytes, the sequence number in the first two (little endian).
fn classic_payload(seq: u32) -> Vec<u8> {
    let len = 2 + (seq % 7) as usize;
    let mut data = vec![0u8; len];
    data[..2].copy_from_slice(&(seq as u16).to_le_bytes());
    for (k, byte) in data.iter_mut().enumerate().skip(2) {
        *byte = (seq as u8).wrapping_mul(31).wrapping_add(k as u8);
    }
    data
}

/// The classic data frame number `seq`.
pub fn classic_frame(seq: u32) -> CanFrame {
    CanFrame::new(classic_id(seq), &classic_payload(seq)).expect("at most 8 bytes")
}

/// Checks that `got` is the classic data frame number `seq`.
pub fn check_classic(seq: u32, got: &CanAnyFrame) -> Result<(), String> {
    let CanAnyFrame::Normal(frame) = got else {
        return Err(format!("frame {seq}: expected a classic data frame, got {got:?}"));
    };
    let want_id = Id::Standard(classic_id(seq));
    if frame.id() != want_id || frame.data() != classic_payload(seq).as_slice() {
        return Err(format!(
            "frame {seq}: expected id {want_id:?} data {:02x?}, got id {:?} data {:02x?}",
            classic_payload(seq),
            frame.id(),
            frame.data()
        ));
    }
    Ok(())
}

/// Identifier of the CAN FD test frame (29-bit).
const FD_ID: u32 = 0x0123_4567;

/// Payload of the CAN FD test frame: the largest an FD frame carries.
fn fd_payload() -> Vec<u8> {
    (0..64u8).map(|k| k.wrapping_mul(3) ^ 0xa5).collect()
}

/// The CAN FD test frame: extended id, 64 bytes, bit-rate switch set.
pub fn fd_frame() -> CanFdFrame {
    let id = ExtendedId::new(FD_ID).expect("29-bit id");
    let mut frame = CanFdFrame::new(id, &fd_payload()).expect("64 bytes fit an FD frame");
    frame.set_brs(true);
    frame
}

/// Checks that `got` is the CAN FD test frame.
pub fn check_fd(got: &CanAnyFrame) -> Result<(), String> {
    let CanAnyFrame::Fd(frame) = got else {
        return Err(format!("expected the CAN FD frame, got {got:?}"));
    };
    let want_id = Id::Extended(ExtendedId::new(FD_ID).expect("29-bit id"));
    if frame.id() != want_id || frame.data() != fd_payload().as_slice() || !frame.is_brs() {
        return Err(format!(
            "CAN FD frame mismatch: id {:?} brs {} data {:02x?}",
            frame.id(),
            frame.is_brs(),
            frame.data()
        ));
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn classic_frames_round_trip_through_the_checker() {
        for seq in [0, 1, 6, 7, 292, 999, 65_535] {
            let frame = CanAnyFrame::from(classic_frame(seq));
            check_classic(seq, &frame).unwrap();
        }
    }

    #[test]
    fn neighbouring_frames_are_told_apart() {
        let frame = CanAnyFrame::from(classic_frame(41));
        assert!(check_classic(42, &frame).is_err());
        assert!(check_classic(41 + 65_536, &frame).is_err(), "the id differs even where seq wraps");
    }

    #[test]
    fn fd_frame_is_full_length_with_brs() {
        let frame = CanAnyFrame::Fd(fd_frame());
        check_fd(&frame).unwrap();
        let mut other = fd_frame();
        other.set_brs(false);
        assert!(check_fd(&CanAnyFrame::Fd(other)).is_err());
    }
}
