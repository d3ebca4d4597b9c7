//! Checks the length prefixes inside an MCAP record's body before the `mcap` crate parses it.
//! Its parser (binrw) reserves a string's or a map's declared length before reading it, so a
//! damaged 4-byte length costs a 4 GiB allocation (found by fuzzing, see ROBUSTNESS.md). Here
//! every length is held against the bytes actually left; a record that fails is damaged and is
//! skipped like any other unreadable record.

use mcap::records::op;

/// A cursor over a record body that only checks sizes.
struct Body<'a> {
    rest: &'a [u8],
}

impl Body<'_> {
    fn fixed(&mut self, n: usize, what: &str) -> Result<(), String> {
        if self.rest.len() < n {
            return Err(format!("{what}: {n} bytes needed, {} left", self.rest.len()));
        }
        self.rest = &self.rest[n..];
        Ok(())
    }

    fn u32(&mut self, what: &str) -> Result<usize, String> {
        let bytes = self.rest.get(..4).ok_or_else(|| format!("{what}: no length"))?;
        let n = u32::from_le_bytes([bytes[0], bytes[1], bytes[2], bytes[3]]) as usize;
        self.rest = &self.rest[4..];
        Ok(n)
    }

    /// A u32 length, then that many bytes (a string, or a map or array by its byte length).
    fn prefixed(&mut self, what: &str) -> Result<(), String> {
        let n = self.u32(what)?;
        self.fixed(n, what)
    }

    /// A map of strings to strings by its byte length: every key and value checked too (the
    /// parser reserves each string's length as it goes).
    fn string_map(&mut self, what: &str) -> Result<(), String> {
        let n = self.u32(what)?;
        let bytes = self.rest.get(..n).ok_or_else(|| format!("{what}: {n} bytes needed, {} left", self.rest.len()))?;
        self.rest = &self.rest[n..];
        let mut entries = Body { rest: bytes };
        while !entries.rest.is_empty() {
            entries.prefixed(what)?;
            entries.prefixed(what)?;
        }
        Ok(())
    }
}

/// `Ok` when every length prefix of a record of `opcode` fits in `body`. Records whose fields
/// all have fixed sizes (messages, data end, footer) and opcodes we do not parse pass.
pub fn check(opcode: u8, body: &[u8]) -> Result<(), String> {
    let mut b = Body { rest: body };
    match opcode {
        op::SCHEMA => {
            b.fixed(2, "schema id")?;
            b.prefixed("schema name")?;
            b.prefixed("schema encoding")?;
            b.prefixed("schema data")
        }
        op::CHANNEL => {
            b.fixed(4, "channel and schema id")?;
            b.prefixed("channel topic")?;
            b.prefixed("message encoding")?;
            b.string_map("channel metadata")
        }
        op::CHUNK => {
            b.fixed(28, "chunk times, size and CRC")?;
            b.prefixed("chunk compression")?;
            b.fixed(8, "chunk compressed size")
        }
        op::MESSAGE_INDEX => {
            b.fixed(2, "channel id")?;
            b.prefixed("message index entries")
        }
        op::CHUNK_INDEX => {
            b.fixed(32, "chunk index times and offsets")?;
            b.prefixed("message index offsets")?;
            b.fixed(8, "message index length")?;
            b.prefixed("chunk compression")?;
            b.fixed(16, "chunk sizes")
        }
        op::ATTACHMENT_INDEX => {
            b.fixed(40, "attachment offsets, times and size")?;
            b.prefixed("attachment name")?;
            b.prefixed("attachment media type")
        }
        op::METADATA_INDEX => {
            b.fixed(16, "metadata offset and length")?;
            b.prefixed("metadata name")
        }
        op::STATISTICS => {
            b.fixed(26, "statistics counts")?;
            b.fixed(16, "statistics times")?;
            b.prefixed("channel message counts")
        }
        op::METADATA => {
            b.prefixed("metadata name")?;
            b.string_map("metadata map")
        }
        op::HEADER => {
            b.prefixed("profile")?;
            b.prefixed("library")
        }
        _ => Ok(()),
    }
}

/// `Ok` when every record of an MCAP file's summary section passes [`check`], so that the
/// crate's summary reader can be trusted with it. A file without a readable footer passes (the
/// reader then finds no summary).
pub fn check_summary(bytes: &[u8]) -> Result<(), String> {
    const FOOTER: usize = 8 + 1 + 8 + 20;
    let Some(footer_start) = bytes.len().checked_sub(FOOTER) else {
        return Ok(());
    };
    let footer = &bytes[footer_start..];
    if footer[0] != op::FOOTER {
        return Ok(());
    }
    let summary_start = u64::from_le_bytes(footer[9..17].try_into().map_err(|_| "footer")?);
    if summary_start == 0 {
        return Ok(());
    }
    let start = usize::try_from(summary_start).map_err(|_| "summary start beyond the file")?;
    let mut rest = bytes.get(start..footer_start).ok_or("summary start beyond the footer")?;
    while rest.len() >= 9 {
        let opcode = rest[0];
        let len = u64::from_le_bytes(rest[1..9].try_into().map_err(|_| "record length")?);
        let len = usize::try_from(len).map_err(|_| "record length")?;
        let body = rest.get(9..9usize.saturating_add(len)).ok_or("summary record beyond the footer")?;
        check(opcode, body)?;
        rest = &rest[9 + len..];
    }
    Ok(())
}
