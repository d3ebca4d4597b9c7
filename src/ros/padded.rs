//! Publishing wrapper that pads a message's CDR body to a multiple of 4 bytes, as rmw does:
//! Cyclone DDS before 0.10.3 drops fragmented samples of other sizes. Readers ignore the pad.

use serde::ser::{SerializeTuple, Serializer};
use serde::Serialize;
use std::io::Write;

pub struct Padded<T> {
    msg: T,
    pad: usize,
}

/// Counts bytes instead of storing them.
struct Counter(usize);

impl Write for Counter {
    fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
        self.0 += buf.len();
        Ok(buf.len())
    }
    fn flush(&mut self) -> std::io::Result<()> {
        Ok(())
    }
}

/// CDR body length of `msg` (alignment counted from the body start, as on the wire).
pub fn cdr_len<T: Serialize>(msg: &T) -> usize {
    let mut c = Counter(0);
    match cdr_encoding::to_writer::<T, byteorder::LittleEndian, _>(&mut c, msg) {
        Ok(()) => c.0,
        Err(_) => 0,
    }
}

impl<T: Serialize> Padded<T> {
    pub fn new(msg: T) -> Self {
        let pad = (4 - cdr_len(&msg) % 4) % 4;
        Self { msg, pad }
    }
}

impl<T: Serialize> Serialize for Padded<T> {
    fn serialize<S: Serializer>(&self, serializer: S) -> Result<S::Ok, S::Error> {
        let mut t = serializer.serialize_tuple(1 + self.pad)?;
        t.serialize_element(&self.msg)?;
        for _ in 0..self.pad {
            t.serialize_element(&0u8)?;
        }
        t.end()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::msgs::cdr;
    use crate::msgs::std_msgs::Header;

    #[test]
    fn bodies_become_multiples_of_four_and_still_decode() {
        for frame in ["", "a", "ab", "abc", "abcd"] {
            let h = Header::new(Default::default(), frame);
            let bytes = cdr::encode(&Padded::new(h.clone())).expect("encode");
            assert_eq!((bytes.len() - 4) % 4, 0, "{frame:?}");
            assert_eq!(bytes.len() - 4 - cdr_len(&h), (4 - cdr_len(&h) % 4) % 4);
            assert_eq!(cdr::decode::<Header>(&bytes).expect("decode"), h);
        }
    }
}
