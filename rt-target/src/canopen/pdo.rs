//! PDO layouts: which objects sit at which byte of a PDO, built from the bus description
//! (master) or from the mapping entries written by SDO (drive), and packing/unpacking of the
//! little-endian payload (CiA 301 §7.4.7: objects in mapping order, least significant byte first).

use super::od::PdoObject;
use super::sdo::AbortCode;

/// PDOs per direction per node (RPDO1..4, TPDO1..4).
pub const MAX_PDOS: usize = 4;
/// Objects per PDO.
pub const MAX_ENTRIES: usize = 8;

/// The layout of one PDO.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct PdoLayout {
    objects: [PdoObject; MAX_ENTRIES],
    count: u8,
    bytes: u8,
}

impl PdoLayout {
    /// A PDO with nothing mapped.
    pub const EMPTY: PdoLayout = PdoLayout { objects: [PdoObject::Controlword; MAX_ENTRIES], count: 0, bytes: 0 };

    /// The layout of `objects` in order; `None` above 8 objects or `max_bytes`.
    pub fn from_objects(objects: &[PdoObject], max_bytes: usize) -> Option<PdoLayout> {
        let mut l = PdoLayout::EMPTY;
        for &o in objects {
            l.push(o, max_bytes).ok()?;
        }
        Some(l)
    }

    /// The layout of CiA 301 mapping entries (`index << 16 | sub << 8 | bits`), as a drive
    /// checks them: an unknown object aborts with "cannot be mapped", too many bytes with "would
    /// exceed PDO length".
    pub fn from_mapping(entries: &[u32], max_bytes: usize) -> Result<PdoLayout, AbortCode> {
        let mut l = PdoLayout::EMPTY;
        for &e in entries {
            let o = PdoObject::from_mapping_entry(e).ok_or(AbortCode::NOT_MAPPABLE)?;
            l.push(o, max_bytes)?;
        }
        Ok(l)
    }

    fn push(&mut self, o: PdoObject, max_bytes: usize) -> Result<(), AbortCode> {
        let bytes = usize::from(self.bytes) + usize::from(o.bits() / 8);
        if usize::from(self.count) >= MAX_ENTRIES || bytes > max_bytes {
            return Err(AbortCode::PDO_TOO_LONG);
        }
        self.objects[usize::from(self.count)] = o;
        self.count += 1;
        self.bytes = bytes as u8;
        Ok(())
    }

    /// The mapped objects, in order.
    pub fn objects(&self) -> &[PdoObject] {
        &self.objects[..usize::from(self.count)]
    }

    /// Payload length in bytes.
    pub fn len(&self) -> usize {
        usize::from(self.bytes)
    }

    /// True when nothing is mapped.
    pub fn is_empty(&self) -> bool {
        self.count == 0
    }

    /// Writes each object's value (`value(o)`, truncated to its size) into `out`, which must
    /// hold [`PdoLayout::len`] bytes.
    pub fn pack(&self, out: &mut [u8], mut value: impl FnMut(PdoObject) -> i64) {
        let mut at = 0;
        for &o in self.objects() {
            let n = usize::from(o.bits() / 8);
            out[at..at + n].copy_from_slice(&value(o).to_le_bytes()[..n]);
            at += n;
        }
    }

    /// Reads each object's value from `data` (sign-extended for signed types). `false`, and no
    /// callback, when `data` is shorter than the layout: CiA 301 says such a PDO is not
    /// processed. Longer data is accepted, as padding to an FD length adds bytes.
    pub fn unpack(&self, data: &[u8], mut sink: impl FnMut(PdoObject, i64)) -> bool {
        if data.len() < self.len() {
            return false;
        }
        let mut at = 0;
        for &o in self.objects() {
            let n = usize::from(o.bits() / 8);
            let mut raw = [0u8; 8];
            raw[..n].copy_from_slice(&data[at..at + n]);
            let unsigned = u64::from_le_bytes(raw);
            let shift = 64 - 8 * n as u32;
            let v = if o.signed() { ((unsigned << shift) as i64) >> shift } else { unsigned as i64 };
            sink(o, v);
            at += n;
        }
        true
    }
}
