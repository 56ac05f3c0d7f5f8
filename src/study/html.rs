//! Text inside the reports' HTML and the plots' SVG.

/// `s` with the five characters that HTML and XML give a meaning escaped: `&` `<` `>` `"`
/// `'` become `&amp;` `&lt;` `&gt;` `&quot;` `&#39;`. Safe in element content and in
/// attribute values quoted with either quote.
#[must_use]
pub fn escape(s: &str) -> String {
    let mut out = String::with_capacity(s.len());
    for c in s.chars() {
        match c {
            '&' => out.push_str("&amp;"),
            '<' => out.push_str("&lt;"),
            '>' => out.push_str("&gt;"),
            '"' => out.push_str("&quot;"),
            '\'' => out.push_str("&#39;"),
            c => out.push(c),
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::escape;

    #[test]
    fn escapes_the_five_special_characters_and_nothing_else() {
        assert_eq!(
            escape(r#"a & b < c > d "e" 'f' é"#),
            "a &amp; b &lt; c &gt; d &quot;e&quot; &#39;f&#39; é"
        );
        assert_eq!(escape("&amp;"), "&amp;amp;");
        assert_eq!(escape(""), "");
    }
}
