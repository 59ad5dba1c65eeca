//! The report's building blocks: Markdown templates with `{{name}}`
//! placeholders, markdown tables, and figures described as data (drawn by
//! the caller: the summaries do not depend on a plotting library).
//!
//! A template file holds named fragments, each introduced by a line
//! `<!-- fragment: NAME -->` and running to the next such line; text before
//! the first fragment is a comment for the reader. A fragment's text is kept
//! as written except for its trailing newlines, so paragraphs are joined by
//! the code ([`Section::para`] ends each with a blank line).

use super::{Check, ExpError};

/// A parsed template file.
pub struct Template {
    /// File name, for error messages.
    name: &'static str,
    /// `(fragment name, text)` in file order.
    fragments: Vec<(&'static str, &'static str)>,
}

const MARKER_START: &str = "<!-- fragment: ";
const MARKER_END: &str = " -->";

impl Template {
    /// Parse the template `text` of file `name`.
    pub fn parse(name: &'static str, text: &'static str) -> Self {
        let mut fragments = Vec::new();
        let mut current: Option<(&'static str, usize)> = None;
        let mut offset = 0;
        for line in text.split_inclusive('\n') {
            let bare = line.trim_end_matches(['\n', '\r']);
            let marker = bare
                .strip_prefix(MARKER_START)
                .and_then(|rest| rest.strip_suffix(MARKER_END));
            if let Some(fragment) = marker {
                if let Some((open, start)) = current.take() {
                    fragments.push((open, &text[start..offset]));
                }
                current = Some((fragment.trim(), offset + line.len()));
            }
            offset += line.len();
        }
        if let Some((open, start)) = current {
            fragments.push((open, &text[start..]));
        }
        let fragments = fragments
            .into_iter()
            .map(|(n, t)| (n, t.trim_end_matches(['\n', '\r'])))
            .collect();
        Self { name, fragments }
    }

    /// Fragment `fragment` as written (without its trailing newlines).
    pub fn get(&self, fragment: &str) -> Result<&'static str, ExpError> {
        self.fragments
            .iter()
            .find(|f| f.0 == fragment)
            .map(|f| f.1)
            .ok_or_else(|| format!("template {}: no fragment {fragment:?}", self.name).into())
    }

    /// Fragment `fragment` with every `{{key}}` replaced by its value in
    /// `vars`; an error names a placeholder without a value.
    pub fn fill(&self, fragment: &str, vars: &[(&str, &str)]) -> Result<String, ExpError> {
        let text = self.get(fragment)?;
        let mut out = String::with_capacity(text.len());
        let mut rest = text;
        while let Some(open) = rest.find("{{") {
            out.push_str(&rest[..open]);
            let after = &rest[open + 2..];
            let close = after.find("}}").ok_or_else(|| -> ExpError {
                format!("template {}/{fragment}: unclosed {{{{", self.name).into()
            })?;
            let key = after[..close].trim();
            let value = vars
                .iter()
                .find(|v| v.0 == key)
                .ok_or_else(|| -> ExpError {
                    format!(
                        "template {}/{fragment}: no value for {{{{{key}}}}}",
                        self.name
                    )
                    .into()
                })?;
            out.push_str(value.1);
            rest = &after[close + 2..];
        }
        out.push_str(rest);
        Ok(out)
    }

    /// The labels of a figure from fragment `fragment` (filled as
    /// [`Template::fill`]): one line `key: value` for each of `file`,
    /// `title`, `x`, `y` and `caption`.
    pub fn labels(&self, fragment: &str, vars: &[(&str, &str)]) -> Result<Labels, ExpError> {
        let text = self.fill(fragment, vars)?;
        let field = |key: &str| -> Result<String, ExpError> {
            text.lines()
                .find_map(|line| line.strip_prefix(key)?.strip_prefix(": "))
                .map(str::to_string)
                .ok_or_else(|| {
                    format!("template {}/{fragment}: no line `{key}: ...`", self.name).into()
                })
        };
        Ok(Labels {
            file: field("file")?,
            title: field("title")?,
            x: field("x")?,
            y: field("y")?,
            caption: field("caption")?,
        })
    }
}

/// A markdown table: `header` (the header and separator lines, from a
/// template) and the rows, followed by a blank line.
pub fn table(header: &str, rows: &[Vec<String>]) -> String {
    let mut s = String::new();
    s.push_str(header);
    s.push('\n');
    for row in rows {
        s.push_str(&format!("| {} |\n", row.join(" | ")));
    }
    s.push('\n');
    s
}

/// One series of a line or scatter chart.
#[derive(Clone, Debug)]
pub struct Series {
    /// Legend entry.
    pub name: String,
    /// Points `(x, y)`.
    pub points: Vec<(f64, f64)>,
    /// Draw markers only (a scatter) instead of a line.
    pub markers: bool,
    /// Dashed (drawn thinner and lighter), for references and limits.
    pub reference: bool,
}

impl Series {
    /// A solid line.
    pub fn line(name: impl Into<String>, points: Vec<(f64, f64)>) -> Self {
        Self {
            name: name.into(),
            points,
            markers: false,
            reference: false,
        }
    }
    /// Markers with a connecting line.
    pub fn markers(name: impl Into<String>, points: Vec<(f64, f64)>) -> Self {
        Self {
            markers: true,
            ..Self::line(name, points)
        }
    }
    /// A thin reference line.
    pub fn reference(name: impl Into<String>, points: Vec<(f64, f64)>) -> Self {
        Self {
            reference: true,
            ..Self::line(name, points)
        }
    }
}

/// Axis labels, title and caption of a figure (from a template, see
/// [`Template::labels`]).
#[derive(Clone, Debug)]
pub struct Labels {
    /// File stem (without extension).
    pub file: String,
    /// Title drawn on the plot.
    pub title: String,
    /// x axis label with unit.
    pub x: String,
    /// y axis label with unit.
    pub y: String,
    /// Caption under the image in the report (cites the thesis).
    pub caption: String,
}

/// One cell of a heat map.
#[derive(Clone, Debug)]
pub struct Cell {
    /// Value shown by colour (and printed).
    pub value: f64,
    /// Marked as a failure (drawn hatched black, labelled `FALL`).
    pub failed: bool,
}

/// A heat map: `cells[row][col]`, columns labelled `cols`, rows `rows`.
#[derive(Clone, Debug)]
pub struct HeatMap {
    /// Column labels (x).
    pub cols: Vec<String>,
    /// Row labels (y, bottom to top).
    pub rows: Vec<String>,
    /// Cells, `None` = not run.
    pub cells: Vec<Vec<Option<Cell>>>,
    /// Value at which the colour saturates (red).
    pub max_value: f64,
}

/// What a figure shows.
#[derive(Clone, Debug)]
pub enum Chart {
    /// A line chart; the y range includes 0 if `include_zero`.
    Lines {
        /// The series.
        series: Vec<Series>,
        /// Whether the y range includes 0.
        include_zero: bool,
    },
    /// A grouped bar chart over categories.
    Bars {
        /// Category labels (x).
        categories: Vec<String>,
        /// `(legend entry, one value per category)`.
        series: Vec<(String, Vec<f64>)>,
    },
    /// A heat map.
    Heat(HeatMap),
}

/// A figure of the report, written as `<file>.png` and `<file>.svg`.
#[derive(Clone, Debug)]
pub struct Figure {
    /// Labels and file stem.
    pub labels: Labels,
    /// The chart.
    pub chart: Chart,
}

/// A section of the report.
#[derive(Clone, Debug, Default)]
pub struct Section {
    /// Markdown body (without the heading).
    pub markdown: String,
    /// The checks of this experiment.
    pub checks: Vec<Check>,
    /// The figures the markdown links to.
    pub figures: Vec<Figure>,
}

impl Section {
    /// Append `text` as a paragraph (followed by a blank line).
    pub fn para(&mut self, text: &str) {
        self.markdown.push_str(text);
        self.markdown.push_str("\n\n");
    }

    /// A section that starts with the paragraph `intro`.
    pub fn with_intro(intro: &str) -> Self {
        let mut section = Self::default();
        section.para(intro);
        section
    }

    /// Append a table (see [`table`]).
    pub fn table(&mut self, header: &str, rows: &[Vec<String>]) {
        self.markdown.push_str(&table(header, rows));
    }

    /// Append a check.
    pub fn check(&mut self, check: Check) {
        self.checks.push(check);
    }

    /// Append figure `chart` and its image link (`link_prefix` + file stem).
    pub fn figure(&mut self, link_prefix: &str, labels: Labels, chart: Chart) {
        self.markdown.push_str(&format!(
            "![{title}]({p}{f}.png)\n\n*{caption}* ([SVG]({p}{f}.svg))\n\n",
            title = labels.title,
            p = link_prefix,
            f = labels.file,
            caption = labels.caption
        ));
        self.figures.push(Figure { labels, chart });
    }

    /// Append a line chart.
    pub fn lines(&mut self, ctx: &super::Ctx, labels: Labels, series: Vec<Series>, zero: bool) {
        let chart = Chart::Lines {
            series,
            include_zero: zero,
        };
        self.figure(&ctx.link_prefix, labels, chart);
    }

    /// Append a grouped bar chart.
    pub fn bars(
        &mut self,
        ctx: &super::Ctx,
        labels: Labels,
        categories: Vec<String>,
        series: Vec<(String, Vec<f64>)>,
    ) {
        let chart = Chart::Bars { categories, series };
        self.figure(&ctx.link_prefix, labels, chart);
    }

    /// Append a heat map.
    pub fn heat(&mut self, ctx: &super::Ctx, labels: Labels, map: HeatMap) {
        self.figure(&ctx.link_prefix, labels, Chart::Heat(map));
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const TEXT: &str = "A comment.\n<!-- fragment: one -->\nHello {{who}},\n\nbye.\n\n<!-- fragment: two -->\n\n| a | b |\n|---|---|\n";

    #[test]
    fn fragments_are_split_at_markers_and_filled() {
        let t = Template::parse("test.md", TEXT);
        let names: Vec<&str> = t.fragments.iter().map(|f| f.0).collect();
        assert_eq!(names, ["one", "two"]);
        assert_eq!(
            t.fill("one", &[("who", "you")]).expect("filled"),
            "Hello you,\n\nbye."
        );
        assert_eq!(t.get("two").expect("two"), "\n| a | b |\n|---|---|");
        assert!(t.fill("one", &[]).is_err(), "a placeholder without value");
        assert!(t.get("three").is_err());
        let figure = Template::parse(
            "figure.md",
            "<!-- fragment: f -->\nfile: a-{{id}}\ntitle: T {{id}}\nx: time (s)\ny: v: m/s\ncaption: C.\n",
        );
        let labels = figure.labels("f", &[("id", "7")]).expect("labels");
        assert_eq!(
            (
                labels.file.as_str(),
                labels.title.as_str(),
                labels.y.as_str()
            ),
            ("a-7", "T 7", "v: m/s")
        );
        assert!(t.labels("one", &[("who", "me")]).is_err(), "no such lines");
        let rows = vec![vec!["1".to_string(), "2".to_string()]];
        assert_eq!(
            table("| a | b |\n|---|---|", &rows),
            "| a | b |\n|---|---|\n| 1 | 2 |\n\n"
        );
    }
}
