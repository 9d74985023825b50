//! The slices of a universal (fat) Mach-O file, read from its header (big-endian `fat_header`
//! and `fat_arch` records), for the tests that check the macOS binaries.

/// `CPU_TYPE_X86_64` and `CPU_TYPE_ARM64` of `<mach/machine.h>`.
pub const CPU_X86_64: u32 = 0x0100_0007;
pub const CPU_ARM64: u32 = 0x0100_000c;

/// One architecture's slice: its CPU type and where its bytes are.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FatSlice {
    pub cpu_type: u32,
    pub offset: usize,
    pub size: usize,
}

fn be32(d: &[u8], at: usize) -> Result<u32, String> {
    d.get(at..at + 4)
        .map(|b| u32::from_be_bytes(b.try_into().unwrap()))
        .ok_or_else(|| format!("truncated at {at}"))
}

pub fn fat_slices(data: &[u8]) -> Result<Vec<FatSlice>, String> {
    if be32(data, 0)? != 0xcafe_babe {
        return Err("not a universal Mach-O file (no FAT_MAGIC)".into());
    }
    (0..be32(data, 4)? as usize)
        .map(|k| {
            let at = 8 + 20 * k;
            let (offset, size) = (be32(data, at + 8)? as usize, be32(data, at + 12)? as usize);
            if offset.checked_add(size).is_none_or(|end| end > data.len()) {
                return Err(format!("slice {k} runs past the end of the file"));
            }
            Ok(FatSlice {
                cpu_type: be32(data, at)?,
                offset,
                size,
            })
        })
        .collect()
}
