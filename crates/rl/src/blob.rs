//! f32 arrays as base64 text (little-endian IEEE 754 bytes, RFC 4648 alphabet with padding), so
//! that a replay buffer in a resumable checkpoint stays JSON yet costs 4/3 bytes per byte, bit
//! for bit (NaN payloads and signed zeros included).

const ALPHABET: &[u8; 64] = b"ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";

/// Encode `v` as base64 of its little-endian bytes.
pub fn encode_f32(v: &[f32]) -> String {
    let bytes: Vec<u8> = v.iter().flat_map(|x| x.to_le_bytes()).collect();
    let mut out = String::with_capacity(bytes.len().div_ceil(3) * 4);
    for chunk in bytes.chunks(3) {
        let b = [
            chunk[0],
            chunk.get(1).copied().unwrap_or(0),
            chunk.get(2).copied().unwrap_or(0),
        ];
        let n = (u32::from(b[0]) << 16) | (u32::from(b[1]) << 8) | u32::from(b[2]);
        for (k, shift) in [18u32, 12, 6, 0].into_iter().enumerate() {
            if k <= chunk.len() {
                out.push(ALPHABET[((n >> shift) & 63) as usize] as char);
            } else {
                out.push('=');
            }
        }
    }
    out
}

/// Decode what [`encode_f32`] wrote; `None` on a character outside the alphabet, bad padding or
/// a byte count that is not a multiple of 4.
pub fn decode_f32(s: &str) -> Option<Vec<f32>> {
    let s = s.as_bytes();
    if s.len() % 4 != 0 {
        return None;
    }
    let value = |c: u8| -> Option<u32> {
        Some(match c {
            b'A'..=b'Z' => c - b'A',
            b'a'..=b'z' => c - b'a' + 26,
            b'0'..=b'9' => c - b'0' + 52,
            b'+' => 62,
            b'/' => 63,
            _ => return None,
        } as u32)
    };
    let mut bytes = Vec::with_capacity(s.len() / 4 * 3);
    for (i, q) in s.chunks(4).enumerate() {
        let last = i + 1 == s.len() / 4;
        let pad = q.iter().rev().take_while(|&&c| c == b'=').count();
        if pad > 2 || (pad > 0 && !last) {
            return None;
        }
        let mut n = 0u32;
        for &c in &q[..4 - pad] {
            n = (n << 6) | value(c)?;
        }
        n <<= 6 * pad as u32;
        let b = [(n >> 16) as u8, (n >> 8) as u8, n as u8];
        bytes.extend_from_slice(&b[..3 - pad]);
    }
    if bytes.len() % 4 != 0 {
        return None;
    }
    Some(
        bytes
            .chunks_exact(4)
            .map(|c| f32::from_le_bytes([c[0], c[1], c[2], c[3]]))
            .collect(),
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn round_trips_bit_for_bit_at_every_length() {
        let all: Vec<f32> = [0.0, -0.0, 1.5, f32::MIN_POSITIVE, f32::MAX, -3.25e-7]
            .into_iter()
            .chain([f32::from_bits(0x7fc0_0001), f32::INFINITY])
            .collect();
        for n in 0..all.len() {
            let s = encode_f32(&all[..n]);
            let back = decode_f32(&s).unwrap();
            let bits = |v: &[f32]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
            assert_eq!(bits(&back), bits(&all[..n]));
        }
    }

    #[test]
    fn matches_rfc_4648_and_refuses_garbage() {
        // 1.0f32 = 00 00 80 3f → "AACAPw==".
        assert_eq!(encode_f32(&[1.0]), "AACAPw==");
        assert!(decode_f32("AACAPw=").is_none());
        assert!(decode_f32("AA*APw==").is_none());
        assert!(decode_f32("AA==AACA").is_none());
        assert!(decode_f32("AACA").is_none()); // 3 bytes: not an f32
    }
}
