//! Tiles: a frame cut into bands of rows that are computed apart (on other machines, as a
//! job array) and merged into the bit-identical whole.
//!
//! Every per-pixel quantity of the ground truth is a function of the pixel alone: its
//! receiver (the camera G-buffer's pixel centre) and its random numbers, keyed by the
//! frame's pixel index ([`crate::raster::SurfaceBuffer::frame_index`]). A band of rows
//! therefore computes exactly the frame's values for its rows, and pasting the bands
//! together gives the frame's images bit for bit.

use std::ops::Range;

use crate::error::{Error, Result};

/// Tile `index` of `count`: the band of rows `index * H / count .. (index + 1) * H / count`
/// (rounded down) of a frame `H` rows high. The bands of `0..count` cover every row once.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Tile {
    /// Which band, from 0.
    pub index: u32,
    /// How many bands the frame is cut into, at least 1.
    pub count: u32,
}

impl Tile {
    /// The largest number of tiles accepted.
    pub const MAX_COUNT: u32 = 65_536;

    /// Parses `K/N` (tile `K` of `N`, `0 <= K < N`); errors name `field`.
    pub fn parse(text: &str, field: &str) -> Result<Tile> {
        let bad = |why: String| Error::parameter(field, format!("`{text}`: {why}"));
        let (k, n) = text
            .split_once('/')
            .ok_or_else(|| bad("expected K/N, tile K of N (K from 0)".into()))?;
        let number = |s: &str, what: &str| {
            s.trim()
                .parse::<u32>()
                .map_err(|_| bad(format!("{what} `{s}` is not a whole number")))
        };
        let (index, count) = (number(k, "K")?, number(n, "N")?);
        if count == 0 || count > Tile::MAX_COUNT {
            return Err(bad(format!("N must be in 1..={}", Tile::MAX_COUNT)));
        }
        if index >= count {
            return Err(bad(format!("K must be in 0..{count} (tiles count from 0)")));
        }
        Ok(Tile { index, count })
    }

    /// The rows of this tile in a frame `height` rows high; empty when the frame has fewer
    /// rows than tiles and this one gets none.
    pub fn rows(self, height: u32) -> Range<u32> {
        let edge = |k: u32| (u64::from(k) * u64::from(height) / u64::from(self.count)) as u32;
        edge(self.index)..edge(self.index + 1)
    }

    /// Checks that every tile of the frame `height` rows high has rows (at most `height`
    /// tiles); this tile's rows. Errors name `field`.
    pub fn check(self, height: u32, field: &str) -> Result<Range<u32>> {
        let rows = self.rows(height);
        if self.count > height || rows.is_empty() {
            return Err(Error::parameter(
                field,
                format!(
                    "tile {}/{}: a frame {height} rows high has rows for at most {height} \
                     tiles",
                    self.index, self.count
                ),
            ));
        }
        Ok(rows)
    }
}

impl std::fmt::Display for Tile {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}/{}", self.index, self.count)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_bands_cover_every_row_once_in_order() {
        for height in [1, 2, 7, 720, 1081] {
            for count in 1..=9u32.min(height) {
                let mut next = 0;
                for index in 0..count {
                    let rows = Tile { index, count }.rows(height);
                    assert_eq!(rows.start, next, "{height} {index}/{count}");
                    assert!(!rows.is_empty());
                    // Balanced: the bands differ by at most one row.
                    let ideal = height / count;
                    assert!(rows.len() as u32 >= ideal && rows.len() as u32 <= ideal + 1);
                    next = rows.end;
                }
                assert_eq!(next, height);
            }
        }
    }

    #[test]
    fn parsing_names_what_is_wrong() {
        assert_eq!(
            Tile::parse("3/8", "--tile").ok(),
            Some(Tile { index: 3, count: 8 })
        );
        for (text, why) in [
            ("3", "K/N"),
            ("8/8", "0..8"),
            ("1/0", "1..="),
            ("a/2", "`a`"),
            ("-1/2", "`-1`"),
        ] {
            let e = Tile::parse(text, "--tile").expect_err(text).to_string();
            assert!(e.contains("--tile") && e.contains(why), "{text}: {e}");
        }
        let e = Tile { index: 4, count: 5 }
            .check(3, "--tile")
            .expect_err("no rows");
        assert!(e.to_string().contains("at most 3 tiles"), "{e}");
    }
}
