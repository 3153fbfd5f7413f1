//! Figures inside the README's prose, of two kinds: a figure the code computes is written between
//! `<!--r:NAME-->` and `<!--/r-->` ([`RESULT`]), a benchmark's figure between
//! `<!--b:BENCH.NAME-->` and `<!--/b-->` ([`BENCH`], from `docs/bench/BENCH.json`); both are
//! invisible once rendered, and [`fill`] replaces what stands there with the figure's value.
//! A marker with an unknown name and an unclosed marker are errors, and so is a computed
//! figure the README never quotes (a benchmark may record more than the README quotes).

use anyhow::{Result, bail};

/// One kind of marker: its tag (`r` in `<!--r:NAME-->`), where its figures come from (for the
/// messages), and whether every figure of that source must be quoted.
pub struct Kind {
    tag: &'static str,
    source: &'static str,
    every_figure_quoted: bool,
}

/// Figures computed by `ballbot results` from the code.
pub const RESULT: Kind =
    Kind { tag: "r", source: "`ballbot results` computes", every_figure_quoted: true };

/// Figures a benchmark wrote into its file under `docs/bench/`.
pub const BENCH: Kind = Kind {
    tag: "b",
    source: "a benchmark's file under docs/bench/ has",
    every_figure_quoted: false,
};

/// A marked figure whose text in the README is not its value.
#[derive(Debug, Clone, PartialEq)]
pub struct Moved {
    /// The README's line of the marker, from 1.
    pub line: usize,
    /// The marker as written, `b:lockstep.mp_us`.
    pub marker: String,
    /// What the README says.
    pub says: String,
    /// The figure's value.
    pub value: String,
}

impl std::fmt::Display for Moved {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "line {}: the figure `{}` reads `{}`, its source says `{}`",
            self.line, self.marker, self.says, self.value
        )
    }
}

/// The text with every marked figure of one kind filled in, and the figures that moved.
#[derive(Debug)]
pub struct Filled {
    /// The text with the values in place.
    pub text: String,
    /// Each marker whose text was not its value, in the order of the text.
    pub moved: Vec<Moved>,
}

/// `text` with the value of every figure of `kind` replaced by the one in `figures` (name,
/// value).
pub fn fill<N: AsRef<str>>(text: &str, figures: &[(N, String)], kind: &Kind) -> Result<Filled> {
    let open = format!("<!--{}:", kind.tag);
    let close = format!("<!--/{}-->", kind.tag);
    const OPEN_END: &str = "-->";
    let mut out = String::with_capacity(text.len());
    let mut moved = Vec::new();
    let mut used = vec![false; figures.len()];
    let mut rest = text;
    while let Some(start) = rest.find(&open) {
        let line = 1 + text[..text.len() - rest.len() + start].matches('\n').count();
        let after = &rest[start + open.len()..];
        let Some(name_end) = after.find(OPEN_END) else {
            bail!("line {line}: `{open}` without its `{OPEN_END}`");
        };
        let name = &after[..name_end];
        let value = &after[name_end + OPEN_END.len()..];
        let Some(close_at) = value.find(&close) else {
            bail!("line {line}: the figure `{name}` has no `{close}`");
        };
        let Some(i) = figures.iter().position(|(n, _)| n.as_ref() == name) else {
            bail!(
                "line {line}: no figure is named `{name}` (no figure {} by that name)",
                kind.source
            );
        };
        used[i] = true;
        let (says, wanted) = (&value[..close_at], &figures[i].1);
        if says != wanted {
            let marker = format!("{}:{name}", kind.tag);
            moved.push(Moved { line, marker, says: says.to_owned(), value: wanted.clone() });
        }
        out.push_str(&rest[..start]);
        out.push_str(&format!("{open}{name}{OPEN_END}{wanted}{close}"));
        rest = &value[close_at + close.len()..];
    }
    out.push_str(rest);
    if kind.every_figure_quoted
        && let Some(i) = used.iter().position(|u| !u)
    {
        bail!("the figure `{}` is computed but the README never quotes it", figures[i].0.as_ref());
    }
    Ok(Filled { text: out, moved })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn marked_figures_are_replaced_and_mistakes_are_named() {
        let figures = vec![("t", "17.455".to_owned()), ("k", "-1.39".to_owned())];
        let text =
            "T* = <!--r:t-->16.5<!--/r--> s, K <!--r:k-->0<!--/r-->, again <!--r:t-->x<!--/r-->";
        let filled = fill(text, &figures, &RESULT).unwrap();
        assert_eq!(
            filled.text,
            "T* = <!--r:t-->17.455<!--/r--> s, K <!--r:k-->-1.39<!--/r-->, again <!--r:t-->17.455<!--/r-->"
        );
        assert_eq!(filled.moved.len(), 3);
        assert_eq!(
            filled.moved[0].to_string(),
            "line 1: the figure `r:t` reads `16.5`, its source says `17.455`"
        );
        let again = fill(&filled.text, &figures, &RESULT).unwrap();
        assert_eq!((again.text, again.moved), (filled.text, vec![]));
        let unknown = fill("a\n<!--r:z-->1<!--/r-->", &figures, &RESULT).unwrap_err().to_string();
        assert!(unknown.contains("line 2") && unknown.contains("`z`"), "{unknown}");
        let unclosed = fill("<!--r:t-->1", &figures, &RESULT).unwrap_err().to_string();
        assert!(unclosed.contains("no `<!--/r-->`"), "{unclosed}");
        let unused = fill("<!--r:t-->1<!--/r-->", &figures, &RESULT).unwrap_err().to_string();
        assert!(unused.contains("`k`") && unused.contains("never quotes"), "{unused}");
    }

    #[test]
    fn bench_markers_are_their_own_kind_and_may_leave_figures_unquoted() {
        let figures = vec![("lockstep.mp_us".to_owned(), "26.3".to_owned())];
        let text = "<!--r:t-->1<!--/r--> and\n<!--b:lockstep.mp_us-->25.0<!--/b--> us";
        let filled = fill(text, &figures, &BENCH).unwrap();
        assert_eq!(
            filled.text,
            "<!--r:t-->1<!--/r--> and\n<!--b:lockstep.mp_us-->26.3<!--/b--> us"
        );
        let moved = &filled.moved[0];
        assert_eq!(
            (moved.line, moved.marker.as_str(), moved.says.as_str()),
            (2, "b:lockstep.mp_us", "25.0")
        );
        assert!(fill("none quoted", &figures, &BENCH).unwrap().moved.is_empty());
        let missing = fill("\n\n<!--b:lockstep.p99-->1<!--/b-->", &figures, &BENCH).unwrap_err();
        assert!(
            missing.to_string().contains("line 3") && missing.to_string().contains("docs/bench")
        );
    }
}
