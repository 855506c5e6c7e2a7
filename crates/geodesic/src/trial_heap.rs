//! The fast-marching trial set: a 4-ary min-heap of (value, vertex) pairs packed in one u64.
//!
//! Non-negative f32 bit patterns order like the values, so `bits << 32 | vertex` compares as
//! (value, vertex): one integer comparison per step, ties broken by vertex id, and the keys sit
//! contiguously (four children in one 32-byte run) instead of behind an index into the value
//! array. There is no decrease-key: a vertex whose value falls is pushed again, and the caller
//! skips the stale entries it pops (the smaller, current entry always comes out first).

/// 4-ary min-heap of (non-negative f32 value, u32 vertex) entries.
#[derive(Debug, Clone, Default)]
pub struct TrialHeap {
    keys: Vec<u64>,
}

const ARITY: usize = 4;

impl TrialHeap {
    /// Number of entries (stale ones included).
    #[cfg(test)]
    pub fn len(&self) -> usize {
        self.keys.len()
    }

    /// Whether no entry is left.
    #[cfg(test)]
    pub fn is_empty(&self) -> bool {
        self.keys.is_empty()
    }

    /// The vertex of the smallest entry, if any.
    #[inline(always)]
    pub fn peek_vertex(&self) -> Option<u32> {
        self.keys.first().map(|&k| k as u32)
    }

    /// The value of the smallest entry, if any.
    #[inline(always)]
    pub fn peek_value(&self) -> Option<f32> {
        self.keys.first().map(|&k| f32::from_bits((k >> 32) as u32))
    }

    /// Every entry (stale ones included), in no particular order.
    pub fn entries(&self) -> impl Iterator<Item = (f32, u32)> + '_ {
        self.keys
            .iter()
            .map(|&k| (f32::from_bits((k >> 32) as u32), k as u32))
    }

    /// Adds `vertex` with `value` (non-negative).
    #[inline(always)]
    pub fn push(&mut self, value: f32, vertex: u32) {
        debug_assert!(value >= 0.0, "trial values are non-negative");
        let key = ((value.to_bits() as u64) << 32) | vertex as u64;
        let mut i = self.keys.len();
        self.keys.push(key);
        while i > 0 {
            let p = (i - 1) / ARITY;
            let pk = self.keys[p];
            if pk <= key {
                break;
            }
            self.keys[i] = pk;
            i = p;
        }
        self.keys[i] = key;
    }

    /// Removes the entry of smallest (value, vertex).
    #[inline(always)]
    pub fn pop(&mut self) -> Option<(f32, u32)> {
        let last = self.keys.pop()?;
        let top = if self.keys.is_empty() {
            last
        } else {
            let top = self.keys[0];
            let len = self.keys.len();
            let mut i = 0;
            loop {
                let first = ARITY * i + 1;
                if first >= len {
                    break;
                }
                let end = (first + ARITY).min(len);
                let mut c = first;
                let mut ck = self.keys[first];
                for j in first + 1..end {
                    let k = self.keys[j];
                    if k < ck {
                        c = j;
                        ck = k;
                    }
                }
                if ck >= last {
                    break;
                }
                self.keys[i] = ck;
                i = c;
            }
            self.keys[i] = last;
            top
        };
        Some((f32::from_bits((top >> 32) as u32), top as u32))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn pops_in_value_then_vertex_order() {
        let mut h = TrialHeap::default();
        let mut want: Vec<(f32, u32)> = (0..1000u32)
            .map(|i| (((i * 7919) % 97) as f32 * 0.5, i))
            .collect();
        for &(k, v) in &want {
            h.push(k, v);
        }
        let mut got = Vec::new();
        for step in 0..400u32 {
            let e = h.pop().unwrap();
            got.push(e);
            if step % 3 == 0 {
                h.push(e.0 + 1.25, 5000 + step);
                want.push((e.0 + 1.25, 5000 + step));
            }
        }
        while let Some(e) = h.pop() {
            got.push(e);
        }
        want.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
        assert_eq!(got, want);
        assert!(h.is_empty());
        assert_eq!(h.len(), 0);
    }
}
