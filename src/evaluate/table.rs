//! The accuracy tables as text: markdown for the report, aligned plain text
//! for the terminal. Both show the same cells. The statistics themselves
//! ([`super::stats`]) know nothing of how they are written.

use super::stats::{AccuracyReport, AccuracyTable, ErrorStats};

const HEADER: [&str; 7] = ["", "n", "abs. error, mean ± sd", "median", "within 10 %", "within 20 %", "bias"];

/// The cells of one row, in [`HEADER`] order.
fn cells(name: &str, s: &ErrorStats) -> [String; 7] {
    [
        name.to_string(),
        s.count.to_string(),
        format!("{} ± {}", pct(s.mean_abs_pct), pct(s.sd_abs_pct)),
        pct(s.median_abs_pct),
        pct(100.0 * s.share_within_10_pct),
        pct(100.0 * s.share_within_20_pct),
        format!("{:+.1} %", s.mean_signed_pct),
    ]
}

fn pct(value: f64) -> String {
    format!("{value:.1} %")
}

fn body(table: &AccuracyTable) -> Vec<[String; 7]> {
    table.rows().iter().map(|(name, stats)| cells(name, stats)).collect()
}

fn markdown(table: &AccuracyTable) -> String {
    let mut out = format!("| {} |\n|:--|--:|--:|--:|--:|--:|--:|\n", HEADER.join(" | "));
    for row in body(table) {
        out.push_str(&format!("| {} |\n", row.join(" | ")));
    }
    out
}

/// Columns padded to their widest cell: names to the left, numbers to the
/// right, so figures line up.
fn plain(table: &AccuracyTable) -> String {
    let mut rows = vec![HEADER.map(String::from)];
    rows.extend(body(table));
    let widths: Vec<usize> =
        (0..HEADER.len()).map(|c| rows.iter().map(|r| r[c].chars().count()).max().unwrap_or(0)).collect();
    let mut out = String::new();
    for row in &rows {
        let line: Vec<String> = row
            .iter()
            .zip(&widths)
            .enumerate()
            .map(|(c, (cell, &w))| if c == 0 { format!("{cell:<w$}") } else { format!("{cell:>w$}") })
            .collect();
        out.push_str(line.join("  ").trim_end());
        out.push('\n');
    }
    out
}

fn report_markdown(report: &AccuracyReport) -> String {
    let model = &report.model;
    let baseline = &report.no_skill;
    format!(
        "# Scale estimation accuracy\n\n\
         The error is the absolute percentage error of the predicted scale, |predicted − true| / true × 100, \
         over {patches} patches of {photos} photos. Bias is the mean signed error: positive when the scale \
         (px/mm) is overestimated, so lengths come out short.\n\n\
         ## The model\n\n{model_table}\n\
         ## The no-skill baseline\n\n\
         A model that ignores the texture and always predicts {constant} px/mm, the mean training label.\n\n\
         {baseline_table}\n{verdict}\n",
        patches = model.per_patch.count,
        photos = model.per_image_median.count,
        model_table = markdown(model),
        constant = format_args!("{:.4}", report.no_skill_constant_px_per_mm),
        baseline_table = markdown(baseline),
        verdict = verdict(model, baseline),
    )
}

/// One sentence on whether the model beats the baseline where it counts:
/// per image, aggregated by median, as the estimator reports a photo.
fn verdict(model: &AccuracyTable, baseline: &AccuracyTable) -> String {
    let (m, b) = (model.per_image_median.mean_abs_pct, baseline.per_image_median.mean_abs_pct);
    let outcome =
        if m < b { "the model beats the no-skill baseline" } else { "the model does not beat the no-skill baseline" };
    format!("Per image (median of patches), the mean error is {} against the baseline's {}: {outcome}.", pct(m), pct(b))
}

impl AccuracyTable {
    /// The table in GitHub markdown.
    pub fn to_markdown(&self) -> String {
        markdown(self)
    }
}

impl std::fmt::Display for AccuracyTable {
    /// The table as aligned plain text, for the terminal.
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&plain(self))
    }
}

impl AccuracyReport {
    /// Both tables with a line on what they mean, in markdown.
    pub fn to_markdown(&self) -> String {
        report_markdown(self)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn stats(mean: f64) -> ErrorStats {
        ErrorStats {
            count: 12,
            mean_abs_pct: mean,
            sd_abs_pct: 4.5,
            median_abs_pct: 6.24,
            share_within_10_pct: 0.75,
            share_within_20_pct: 1.0,
            mean_signed_pct: -1.04,
        }
    }

    fn table(mean: f64) -> AccuracyTable {
        AccuracyTable { per_patch: stats(mean + 2.0), per_image_median: stats(mean), per_image_mean: stats(mean + 1.0) }
    }

    #[test]
    fn markdown_has_a_header_and_one_line_per_row() {
        let md = markdown(&table(7.3));
        let lines: Vec<&str> = md.lines().collect();
        assert_eq!(lines.len(), 5, "{md}");
        assert!(lines[0].starts_with("|  | n | abs. error, mean ± sd"), "{md}");
        assert_eq!(
            lines[3],
            "| per image (median of patches) | 12 | 7.3 % ± 4.5 % | 6.2 % | 75.0 % | 100.0 % | -1.0 % |"
        );
    }

    #[test]
    fn plain_text_lines_up_its_columns() {
        let text = table(7.3).to_string();
        let lines: Vec<&str> = text.lines().collect();
        assert_eq!(lines.len(), 4, "{text}");
        let bias_end = |line: &str| line.chars().count();
        assert!(lines.iter().skip(1).all(|l| bias_end(l) == bias_end(lines[0])), "{text}");
        assert!(lines[1].starts_with("per patch ") && lines[1].ends_with("-1.0 %"), "{text}");
    }

    #[test]
    fn the_verdict_says_which_side_of_the_baseline_the_model_is() {
        assert!(verdict(&table(7.3), &table(30.0)).ends_with("the model beats the no-skill baseline."));
        assert!(verdict(&table(30.0), &table(30.0)).contains("does not beat"));
    }
}
