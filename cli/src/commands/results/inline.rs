//! Figures inside the README's prose: each is written between `<!--r:NAME-->` and `<!--/r-->`
//! (invisible once rendered), and [`fill`] replaces what stands there with the code's value.
//! A marker with an unknown name, an unclosed marker and a figure the README never quotes are
//! errors, so every computed figure is published and every marked one is computed.

use super::differ::Figure;
use anyhow::{Result, bail};

/// What opens a figure's marker, before its name.
const OPEN: &str = "<!--r:";
/// What ends the opening marker.
const OPEN_END: &str = "-->";
/// What closes a figure.
const CLOSE: &str = "<!--/r-->";

/// `text` with the value of every marked figure replaced by the one in `figures`.
pub fn fill(text: &str, figures: &[Figure]) -> Result<String> {
    let mut out = String::with_capacity(text.len());
    let mut used = vec![false; figures.len()];
    let mut rest = text;
    while let Some(start) = rest.find(OPEN) {
        let line = 1 + text[..text.len() - rest.len() + start].matches('\n').count();
        let after = &rest[start + OPEN.len()..];
        let Some(name_end) = after.find(OPEN_END) else {
            bail!("line {line}: `{OPEN}` without its `{OPEN_END}`");
        };
        let name = &after[..name_end];
        let value = &after[name_end + OPEN_END.len()..];
        let Some(close) = value.find(CLOSE) else {
            bail!("line {line}: the figure `{name}` has no `{CLOSE}`");
        };
        let Some(i) = figures.iter().position(|(n, _)| *n == name) else {
            bail!("line {line}: no figure is named `{name}` (`ballbot results` computes none)");
        };
        used[i] = true;
        out.push_str(&rest[..start]);
        out.push_str(&format!("{OPEN}{name}{OPEN_END}{}{CLOSE}", figures[i].1));
        rest = &value[close + CLOSE.len()..];
    }
    out.push_str(rest);
    if let Some(i) = used.iter().position(|u| !u) {
        bail!("the figure `{}` is computed but the README never quotes it", figures[i].0);
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn marked_figures_are_replaced_and_mistakes_are_named() {
        let figures = vec![("t", "17.455".to_owned()), ("k", "-1.39".to_owned())];
        let text =
            "T* = <!--r:t-->16.5<!--/r--> s, K <!--r:k-->0<!--/r-->, again <!--r:t-->x<!--/r-->";
        let filled = fill(text, &figures).unwrap();
        assert_eq!(
            filled,
            "T* = <!--r:t-->17.455<!--/r--> s, K <!--r:k-->-1.39<!--/r-->, again <!--r:t-->17.455<!--/r-->"
        );
        assert_eq!(fill(&filled, &figures).unwrap(), filled);
        let unknown = fill("a\n<!--r:z-->1<!--/r-->", &figures).unwrap_err().to_string();
        assert!(unknown.contains("line 2") && unknown.contains("`z`"), "{unknown}");
        let unclosed = fill("<!--r:t-->1", &figures).unwrap_err().to_string();
        assert!(unclosed.contains("no `<!--/r-->`"), "{unclosed}");
        let unused = fill("<!--r:t-->1<!--/r-->", &figures).unwrap_err().to_string();
        assert!(unused.contains("`k`") && unused.contains("never quotes"), "{unused}");
    }
}
