//! An FMU's GUID, derived from its interface: two builds with the same variables, parameters
//! and defaults share a GUID, any change to them gives another (so a master's stored FMU state
//! or SSP is refused by an FMU it does not fit).

/// `{xxxxxxxx-xxxx-xxxx-xxxx-xxxxxxxxxxxx}` of the 128-bit FNV-1a hash of `interface` (one line
/// per variable, as the FMU writes it), as 38 ASCII bytes: stored inline in a `static`, not on
/// the heap, so nothing is lost when the library is dlclosed.
pub fn of_interface(interface: &str) -> [u8; 38] {
    let mut h: u128 = 0x6c62272e07bb014262b821756295c58d;
    for b in interface.bytes() {
        h ^= b as u128;
        h = h.wrapping_mul(0x0000000001000000000000000000013B);
    }
    let x = format!("{h:032x}");
    let g = format!(
        "{{{}-{}-{}-{}-{}}}",
        &x[0..8],
        &x[8..12],
        &x[12..16],
        &x[16..20],
        &x[20..32]
    );
    let mut out = [0u8; 38];
    out.copy_from_slice(g.as_bytes());
    out
}
