//! The bitmap font every picture's text is drawn with: 5×9-pixel glyphs (a 5×7 body
//! on the baseline, two rows of descender) for printable ASCII, the Greek letters and
//! symbols our labels use (α β γ δ ε θ κ λ μ ν π ρ σ τ φ ω Γ Δ Φ Σ Ω ± × · − ° ²), and a
//! hollow box for anything else.
//!
//! Why our own font: the pictures must be made headless, identically on every machine,
//! with no system font library. The glyphs were drawn for this
//! crate; [`GLYPH_ART`] is the whole design, readable as pictures: bands of ten
//! glyphs, each band a header line naming the glyphs (one every six columns) and nine
//! rows of art, `#` ink and `.` paper. The space is implicit (no ink, fixed advance).
//!
//! Spacing is proportional (a glyph advances by its ink width plus one column), except
//! that the digits all advance by six columns so that tick labels line up. Text is
//! scaled by integer factors only, which keeps every stem crisp. [`layout`] turns a
//! string into placed glyphs and understands two bits of markup for labels:
//! `^{...}` (superscript) and `_{...}` (subscript), set at about two thirds of the size.

use std::collections::HashMap;
use std::sync::OnceLock;

/// Width of every glyph cell in font pixels.
pub const GLYPH_WIDTH: usize = 5;
/// Height of every glyph cell: rows 0..7 above the baseline, 7..9 the descender.
pub const GLYPH_HEIGHT: usize = 9;
/// Rows from the top of a cell to the baseline (the cap height).
pub const CAP_HEIGHT: usize = 7;
/// Advance of the space and of the digits, in font pixels.
const SPACE_ADVANCE: usize = 4;
const DIGIT_ADVANCE: usize = 6;
/// The glyph drawn for characters the font does not have.
pub const MISSING: char = '\u{FFFD}';

/// The font design: see the module doc for how to read it.
pub const GLYPH_ART: &str = r##"
!     "     #     $     %     &     '     (     )     *
..#.. .#.#. .#.#. ..#.. ##... .##.. ..#.. ...#. .#... .....
..#.. .#.#. .#.#. .#### ##..# #..#. ..#.. ..#.. ..#.. ..#..
..#.. ..... ##### #.#.. ...#. #.#.. .#... .#... ...#. #.#.#
..#.. ..... .#.#. .###. ..#.. .#... ..... .#... ...#. .###.
..#.. ..... ##### ..#.# .#... #.#.# ..... .#... ...#. #.#.#
..... ..... .#.#. ####. #..## #..#. ..... ..#.. ..#.. ..#..
..#.. ..... .#.#. ..#.. ...## .##.# ..... ...#. .#... .....
..... ..... ..... ..... ..... ..... ..... ..... ..... .....
..... ..... ..... ..... ..... ..... ..... ..... ..... .....

+     ,     -     .     /     0     1     2     3     4
..... ..... ..... ..... ..... .###. ..#.. .###. ##### ...#.
..#.. ..... ..... ..... ....# #...# .##.. #...# ...#. ..##.
..#.. ..... ..... ..... ...#. #..## ..#.. ....# ..#.. .#.#.
##### ..... .###. ..... ..#.. #.#.# ..#.. ...#. ...#. #..#.
..#.. ..... ..... ..... .#... ##..# ..#.. ..#.. ....# #####
..#.. .##.. ..... .##.. #.... #...# ..#.. .#... #...# ...#.
..... ..#.. ..... .##.. ..... .###. .###. ##### .###. ...#.
..... .#... ..... ..... ..... ..... ..... ..... ..... .....
..... ..... ..... ..... ..... ..... ..... ..... ..... .....

5     6     7     8     9     :     ;     <     =     >
##### ..##. ##### .###. .###. ..... ..... ...#. ..... .#...
#.... .#... ....# #...# #...# .##.. .##.. ..#.. ..... ..#..
####. #.... ...#. #...# #...# .##.. .##.. .#... ##### ...#.
....# ####. ..#.. .###. .#### ..... ..... #.... ..... ....#
....# #...# .#... #...# ....# .##.. .##.. .#... ##### ...#.
#...# #...# .#... #...# ...#. .##.. ..#.. ..#.. ..... ..#..
.###. .###. .#... .###. .##.. ..... .#... ...#. ..... .#...
..... ..... ..... ..... ..... ..... ..... ..... ..... .....
..... ..... ..... ..... ..... ..... ..... ..... ..... .....

?     @     A     B     C     D     E     F     G     H
.###. .###. .###. ####. .###. ####. ##### ##### .###. #...#
#...# #...# #...# #...# #...# #...# #.... #.... #...# #...#
....# #.### #...# #...# #.... #...# #.... #.... #.... #...#
...#. #.#.# ##### ####. #.... #...# ####. ####. #.### #####
..#.. #.### #...# #...# #.... #...# #.... #.... #...# #...#
..... #.... #...# #...# #...# #...# #.... #.... #...# #...#
..#.. .#### #...# ####. .###. ####. ##### #.... .#### #...#
..... ..... ..... ..... ..... ..... ..... ..... ..... .....
..... ..... ..... ..... ..... ..... ..... ..... ..... .....

I     J     K     L     M     N     O     P     Q     R
.###. ..### #...# #.... #...# #...# .###. ####. .###. ####.
..#.. ...#. #..#. #.... ##.## #...# #...# #...# #...# #...#
..#.. ...#. #.#.. #.... #.#.# ##..# #...# #...# #...# #...#
..#.. ...#. ##... #.... #.#.# #.#.# #...# ####. #...# ####.
..#.. ...#. #.#.. #.... #...# #..## #...# #.... #.#.# #.#..
..#.. #..#. #..#. #.... #...# #...# #...# #.... #..#. #..#.
.###. .##.. #...# ##### #...# #...# .###. #.... .##.# #...#
..... ..... ..... ..... ..... ..... ..... ..... ..... .....
..... ..... ..... ..... ..... ..... ..... ..... ..... .....

S     T     U     V     W     X     Y     Z     [     \
.#### ##### #...# #...# #...# #...# #...# ##### .###. .....
#.... ..#.. #...# #...# #...# #...# #...# ....# .#... #....
#.... ..#.. #...# #...# #...# .#.#. .#.#. ...#. .#... .#...
.###. ..#.. #...# #...# #.#.# ..#.. ..#.. ..#.. .#... ..#..
....# ..#.. #...# #...# #.#.# .#.#. ..#.. .#... .#... ...#.
....# ..#.. #...# .#.#. #.#.# #...# ..#.. #.... .#... ....#
####. ..#.. .###. ..#.. .#.#. #...# ..#.. ##### .###. .....
..... ..... ..... ..... ..... ..... ..... ..... ..... .....
..... ..... ..... ..... ..... ..... ..... ..... ..... .....

]     ^     _     `     a     b     c     d     e     f
.###. ..#.. ..... .#... ..... #.... ..... ....# ..... ..##.
...#. .#.#. ..... ..#.. ..... #.... ..... ....# ..... .#..#
...#. #...# ..... ..... .###. #.##. .###. .##.# .###. .#...
...#. ..... ..... ..... ....# ##..# #.... #..## #...# ###..
...#. ..... ..... ..... .#### #...# #.... #...# ##### .#...
...#. ..... ..... ..... #...# #...# #...# #...# #.... .#...
.###. ..... ..... ..... .#### ####. .###. .#### .###. .#...
..... ..... ##### ..... ..... ..... ..... ..... ..... .....
..... ..... ..... ..... ..... ..... ..... ..... ..... .....

g     h     i     j     k     l     m     n     o     p
..... #.... ..#.. ...#. #.... .##.. ..... ..... ..... .....
..... #.... ..... ..... #.... ..#.. ..... ..... ..... .....
.#### #.##. .##.. ..##. #..#. ..#.. ##.#. #.##. .###. ####.
#...# ##..# ..#.. ...#. #.#.. ..#.. #.#.# ##..# #...# #...#
#...# #...# ..#.. ...#. ##... ..#.. #.#.# #...# #...# #...#
#...# #...# ..#.. ...#. #.#.. ..#.. #.#.# #...# #...# #...#
.#### #...# .###. ...#. #..#. .###. #.#.# #...# .###. ####.
....# ..... ..... #..#. ..... ..... ..... ..... ..... #....
.###. ..... ..... .##.. ..... ..... ..... ..... ..... #....

q     r     s     t     u     v     w     x     y     z
..... ..... ..... .#... ..... ..... ..... ..... ..... .....
..... ..... ..... .#... ..... ..... ..... ..... ..... .....
.#### #.##. .#### ###.. #...# #...# #...# #...# #...# #####
#...# ##..# #.... .#... #...# #...# #...# .#.#. #...# ...#.
#...# #.... .###. .#... #...# #...# #.#.# ..#.. #...# ..#..
#...# #.... ....# .#..# #..## .#.#. #.#.# .#.#. #...# .#...
.#### #.... ####. ..##. .##.# ..#.. .#.#. #...# .#### #####
....# ..... ..... ..... ..... ..... ..... ..... ....# .....
....# ..... ..... ..... ..... ..... ..... ..... .###. .....

{     |     }     ~     α     β     γ     δ     ε     θ
...## ..#.. ##... ..... ..... .##.. ..... .###. ..... .###.
..#.. ..#.. ..#.. ..... ..... #..#. ..... #.... ..... #...#
..#.. ..#.. ..#.. .#... .##.# #.#.. #...# .#... .###. #...#
.#... ..#.. ...#. #.#.# #..#. #..#. #...# .###. #.... #####
..#.. ..#.. ..#.. ...#. #..#. #...# .#.#. #...# .##.. #...#
..#.. ..#.. ..#.. ..... #..#. #...# .#.#. #...# #.... #...#
...## ..#.. ##... ..... .##.# ####. ..#.. .###. .###. .###.
..... ..#.. ..... ..... ..... #.... ..#.. ..... ..... .....
..... ..... ..... ..... ..... #.... ..#.. ..... ..... .....

κ     λ     μ     ν     π     ρ     σ     τ     φ     ω
..... #.... ..... ..... ..... ..... ..... ..... ..#.. .....
..... .#... ..... ..... ..... ..... ..... ..... ..#.. .....
#..#. ..#.. #...# #...# ##### .###. .#### ##### .###. .#.#.
#.#.. ..#.. #...# #...# .#.#. #...# #..#. ..#.. #.#.# #...#
##... .#.#. #...# #..#. .#.#. #...# #...# ..#.. #.#.# #.#.#
#.#.. #...# ##.## #.#.. .#.#. #...# #...# ..#.. #.#.# #.#.#
#..#. #...# #.#.# ##... .#..# ####. .###. ...## .###. .#.#.
..... ..... #.... ..... ..... #.... ..... ..... ..#.. .....
..... ..... #.... ..... ..... #.... ..... ..... ..#.. .....

Γ     Δ     Φ     Σ     Ω     ±     ×     ·     −     °
##### ..#.. ..#.. ##### .###. ..#.. ..... ..... ..... .##..
#.... ..#.. .###. #.... #...# ..#.. ..... ..... ..... #..#.
#.... .#.#. #.#.# .#... #...# ##### #...# ..... ..... .##..
#.... .#.#. #.#.# ..#.. #...# ..#.. .#.#. ..#.. ##### .....
#.... #...# #.#.# .#... .#.#. ..#.. ..#.. ..... ..... .....
#.... #...# .###. #.... .#.#. ..... .#.#. ..... ..... .....
#.... ##### ..#.. ##### ##.## ##### #...# ..... ..... .....
..... ..... ..... ..... ..... ..... ..... ..... ..... .....
..... ..... ..... ..... ..... ..... ..... ..... ..... .....

²     �
.##.. #####
...#. #...#
..#.. #...#
.###. #...#
..... #...#
..... #...#
..... #####
..... .....
..... .....
"##;

/// One glyph: its ink as bit rows (bit 4 is the leftmost column) and its spacing.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Glyph {
    rows: [u8; GLYPH_HEIGHT],
    /// First column drawn at the pen position (0 for fixed-width glyphs).
    first_column: u8,
    /// Columns the pen moves on, including the one column of spacing.
    advance: u8,
}

impl Glyph {
    /// Whether the cell has ink at (`column`, `row`), both from the top left.
    pub fn ink(&self, column: usize, row: usize) -> bool {
        column < GLYPH_WIDTH && row < GLYPH_HEIGHT && self.rows[row] & (1 << (4 - column)) != 0
    }

    pub fn has_ink(&self) -> bool {
        self.rows.iter().any(|&r| r != 0)
    }

    pub fn advance(&self) -> usize {
        self.advance as usize
    }

    pub fn first_column(&self) -> usize {
        self.first_column as usize
    }

    fn from_rows(c: char, rows: [u8; GLYPH_HEIGHT]) -> Self {
        let ink = rows.iter().fold(0u8, |acc, r| acc | r);
        if c.is_ascii_digit() || ink == 0 {
            let advance = if ink == 0 {
                SPACE_ADVANCE
            } else {
                DIGIT_ADVANCE
            };
            return Glyph {
                rows,
                first_column: 0,
                advance: advance as u8,
            };
        }
        let first = ink.leading_zeros() as usize - 3;
        let last = 7 - ink.trailing_zeros() as usize - 3;
        Glyph {
            rows,
            first_column: first as u8,
            advance: (last - first + 2) as u8,
        }
    }
}

/// Reads [`GLYPH_ART`]; a malformed band is reported with its line number.
pub fn parse_glyph_art(art: &str) -> Result<HashMap<char, Glyph>, String> {
    let lines: Vec<&str> = art.lines().collect();
    let mut glyphs = HashMap::new();
    let mut i = 0;
    while i < lines.len() {
        if lines[i].trim().is_empty() {
            i += 1;
            continue;
        }
        let header: Vec<char> = lines[i].chars().collect();
        let names: Vec<char> = header.iter().copied().step_by(GLYPH_WIDTH + 1).collect();
        if header
            .iter()
            .enumerate()
            .any(|(k, &c)| k % (GLYPH_WIDTH + 1) != 0 && c != ' ')
        {
            return Err(format!(
                "line {}: glyph names must sit every six columns",
                i + 1
            ));
        }
        if i + GLYPH_HEIGHT >= lines.len() {
            return Err(format!("line {}: band has fewer than nine rows", i + 1));
        }
        let mut rows = vec![[0u8; GLYPH_HEIGHT]; names.len()];
        for (r, line) in lines[i + 1..=i + GLYPH_HEIGHT].iter().enumerate() {
            let cells: Vec<&str> = line.split(' ').collect();
            if cells.len() != names.len() {
                return Err(format!(
                    "line {}: {} cells for {} glyph names",
                    i + 2 + r,
                    cells.len(),
                    names.len()
                ));
            }
            for (g, cell) in cells.iter().enumerate() {
                if cell.len() != GLYPH_WIDTH || !cell.chars().all(|c| c == '#' || c == '.') {
                    return Err(format!(
                        "line {}: cell {cell:?} is not 5 of '#'/'.'",
                        i + 2 + r
                    ));
                }
                rows[g][r] = cell
                    .chars()
                    .fold(0u8, |acc, c| (acc << 1) | u8::from(c == '#'));
            }
        }
        for (&name, rows) in names.iter().zip(rows) {
            if glyphs.insert(name, Glyph::from_rows(name, rows)).is_some() {
                return Err(format!("line {}: glyph {name:?} drawn twice", i + 1));
            }
        }
        i += GLYPH_HEIGHT + 1;
    }
    glyphs.insert(' ', Glyph::from_rows(' ', [0; GLYPH_HEIGHT]));
    Ok(glyphs)
}

fn font() -> &'static HashMap<char, Glyph> {
    static FONT: OnceLock<HashMap<char, Glyph>> = OnceLock::new();
    // The art is a constant checked by the unit tests, so a failure here is a bug.
    FONT.get_or_init(|| parse_glyph_art(GLYPH_ART).expect("GLYPH_ART is well formed"))
}

/// Whether the font draws `c` itself (rather than the missing-glyph box).
pub fn has_glyph(c: char) -> bool {
    font().contains_key(&c)
}

/// The glyph for `c`, or the hollow box for a character the font lacks.
pub fn glyph(c: char) -> &'static Glyph {
    let font = font();
    font.get(&c).unwrap_or_else(|| &font[&MISSING])
}

/// The combining accents our labels use (v̄, t̄, Ē, γ̃): a macron (U+0304) and a tilde
/// (U+0303), drawn over the glyph before them without advancing the pen. Their ink
/// sits in the top rows of the cell; [`layout`] places it one row above the ink of
/// the accented glyph.
fn accent(c: char) -> Option<&'static Glyph> {
    static MACRON: Glyph = Glyph {
        rows: [0b11111, 0, 0, 0, 0, 0, 0, 0, 0],
        first_column: 0,
        advance: 0,
    };
    static TILDE: Glyph = Glyph {
        rows: [0b01101, 0b10110, 0, 0, 0, 0, 0, 0, 0],
        first_column: 0,
        advance: 0,
    };
    match c {
        '\u{304}' => Some(&MACRON),
        '\u{303}' => Some(&TILDE),
        _ => None,
    }
}

/// `mark` placed over `base` (module doc of [`accent`]).
fn accented(base: &PlacedGlyph, mark: &'static Glyph) -> PlacedGlyph {
    let s = base.scale as i32;
    let base_top = (0..GLYPH_HEIGHT)
        .find(|&r| base.glyph.rows[r] != 0)
        .unwrap_or(0) as i32;
    let mark_rows = mark.rows.iter().take_while(|&&r| r != 0).count() as i32;
    let ink_columns = base.glyph.advance().saturating_sub(1) as i32;
    let centre = base.glyph.first_column() as i32 * 2 + ink_columns - 1;
    PlacedGlyph {
        glyph: mark,
        // Centres in half columns: the base's ink centre over the mark's (column 2).
        x: base.x + (centre - 4) * s / 2,
        y: base.y + (base_top - 1 - mark_rows) * s,
        scale: base.scale,
    }
}

/// The integer scale of superscripts and subscripts set in text of scale `scale`.
pub fn script_scale(scale: u32) -> u32 {
    ((2 * scale + 1) / 3).max(1)
}

/// A glyph placed by [`layout`]: its cell's top-left corner in pixels relative to the
/// pen start on the baseline (y grows downwards), and its integer scale.
#[derive(Clone, Copy, Debug)]
pub struct PlacedGlyph {
    pub glyph: &'static Glyph,
    pub x: i32,
    pub y: i32,
    pub scale: u32,
}

/// A laid-out line of text. `width` is the ink advance without trailing spacing;
/// `top` and `bottom` bound every glyph cell (relative to the baseline).
#[derive(Clone, Debug)]
pub struct TextLayout {
    pub glyphs: Vec<PlacedGlyph>,
    pub width: i32,
    pub top: i32,
    pub bottom: i32,
}

/// Places the glyphs of `text` at integer `scale`, with `^{..}` and `_{..}` markup.
pub fn layout(text: &str, scale: u32) -> TextLayout {
    let scale = scale.max(1);
    let mut out = TextLayout {
        glyphs: Vec::new(),
        width: 0,
        top: -((CAP_HEIGHT as u32 * scale) as i32),
        bottom: ((GLYPH_HEIGHT - CAP_HEIGHT) as u32 * scale) as i32,
    };
    let chars: Vec<char> = text.chars().collect();
    let mut pen = 0i32;
    let mut trailing = 0i32;
    let mut i = 0;
    while i < chars.len() {
        let (run, baseline, s) = match (chars[i], chars.get(i + 1)) {
            ('^' | '_', Some('{')) => {
                let close = chars[i + 2..]
                    .iter()
                    .position(|&c| c == '}')
                    .map_or(chars.len(), |p| i + 2 + p);
                let s = script_scale(scale);
                let baseline = if chars[i] == '^' {
                    -4 * scale as i32
                } else {
                    2 * scale as i32
                };
                let run = &chars[i + 2..close];
                i = close + 1;
                (run, baseline, s)
            }
            _ => {
                i += 1;
                (&chars[i - 1..i], 0, scale)
            }
        };
        for &c in run {
            if let Some(mark) = accent(c) {
                if let Some(base) = out.glyphs.last() {
                    let placed = accented(base, mark);
                    out.top = out.top.min(placed.y);
                    out.glyphs.push(placed);
                }
                continue;
            }
            let g = glyph(c);
            let cell_top = baseline - (CAP_HEIGHT as u32 * s) as i32;
            out.glyphs.push(PlacedGlyph {
                glyph: g,
                x: pen - (g.first_column() as u32 * s) as i32,
                y: cell_top,
                scale: s,
            });
            out.top = out.top.min(cell_top);
            out.bottom = out.bottom.max(cell_top + (GLYPH_HEIGHT as u32 * s) as i32);
            pen += (g.advance() as u32 * s) as i32;
            trailing = s as i32;
        }
    }
    out.width = (pen - trailing).max(0);
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_printable_ascii_character_has_its_own_glyph() {
        let font = parse_glyph_art(GLYPH_ART).unwrap();
        for c in (32u8..=126).map(char::from) {
            let g = font.get(&c).unwrap_or_else(|| panic!("no glyph for {c:?}"));
            assert_eq!(g.has_ink(), c != ' ', "{c:?}");
        }
        for c in "αβγδεθκλμνπρστφωΓΔΦΣΩ±×·−°²".chars() {
            assert!(font.contains_key(&c), "no glyph for {c:?}");
        }
    }

    #[test]
    fn glyphs_are_distinct_except_where_the_design_repeats_a_shape() {
        let font = parse_glyph_art(GLYPH_ART).unwrap();
        let mut seen: HashMap<[u8; GLYPH_HEIGHT], char> = HashMap::new();
        // Letters that look alike in every typeface.
        let allowed = [('x', '×'), ('κ', 'k'), ('o', 'ρ'), ('p', 'ρ')];
        for (&c, g) in &font {
            if let Some(&other) = seen.get(&g.rows) {
                assert!(
                    allowed.contains(&(c, other)) || allowed.contains(&(other, c)),
                    "{c:?} and {other:?} are drawn the same"
                );
            }
            seen.insert(g.rows, c);
        }
    }

    #[test]
    fn unknown_characters_get_the_box_and_malformed_art_is_refused() {
        assert!(!has_glyph('€'));
        assert_eq!(glyph('€'), glyph(MISSING));
        assert!(parse_glyph_art("A\n.#.#.\n").is_err());
        assert!(parse_glyph_art("A\n.#.#\n\n\n\n\n\n\n\n").is_err());
    }

    #[test]
    fn spacing_is_proportional_but_digits_are_tabular() {
        assert_eq!(glyph('i').advance(), 4); // ink in columns 1..=3
        assert_eq!(glyph('.').advance(), 3);
        assert_eq!(glyph('M').advance(), 6);
        for d in '0'..='9' {
            assert_eq!(glyph(d).advance(), DIGIT_ADVANCE);
        }
        let l = layout("10", 2);
        assert_eq!(l.width, 2 * (6 + 5));
        assert_eq!(l.top, -14);
    }

    #[test]
    fn combining_accents_sit_over_their_letter_without_advancing() {
        for (text, base) in [("v\u{304}", "v"), ("E\u{304}", "E"), ("γ\u{303}", "γ")] {
            let plain = layout(base, 2);
            let l = layout(text, 2);
            assert_eq!(l.width, plain.width, "{text}");
            assert_eq!(l.glyphs.len(), 2, "{text}");
            let (letter, mark) = (&l.glyphs[0], &l.glyphs[1]);
            assert!(mark.glyph.has_ink() && !std::ptr::eq(mark.glyph, glyph(MISSING)));
            // The mark's lowest ink row lies above the letter's highest.
            let top_ink = |p: &PlacedGlyph| {
                p.y + (0..GLYPH_HEIGHT).find(|&r| p.glyph.rows[r] != 0).unwrap() as i32 * 2
            };
            let mark_bottom =
                mark.y + 2 * (mark.glyph.rows.iter().take_while(|&&r| r != 0).count() as i32);
            assert!(mark_bottom < top_ink(letter), "{text}");
            assert!(l.top <= mark.y, "{text}");
            // Centred over the letter to within a font pixel.
            let centre =
                |x: i32, first: usize, ink: usize| 2 * x + (2 * first + ink - 1) as i32 * 2;
            let letter_ink = letter.glyph.advance() - 1;
            let a = centre(letter.x, letter.glyph.first_column(), letter_ink);
            let b = centre(mark.x, 0, GLYPH_WIDTH);
            assert!((a - b).abs() <= 2 * 2, "{text}: {a} vs {b}");
        }
        // An accent with nothing before it is dropped, never a box.
        assert!(layout("\u{304}", 1).glyphs.is_empty());
    }

    #[test]
    fn superscripts_are_smaller_and_raised() {
        let plain = layout("10", 3);
        let l = layout("10^{-3}", 3);
        assert_eq!(l.glyphs.len(), 4);
        let sup = l.glyphs[2];
        assert_eq!(sup.scale, 2);
        assert!(sup.y < plain.glyphs[0].y);
        assert!(l.top < plain.top);
        assert_eq!(layout("a_{s}", 3).glyphs[1].scale, 2);
        // An unclosed brace keeps the rest as the script.
        assert_eq!(layout("x^{2", 2).glyphs.len(), 2);
    }
}
