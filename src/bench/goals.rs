//! The goals `bench accuracy` is measured against, said from a run: band-limiting against
//! 4x4 supersampling, the general filter against point sampling, the cost of analytic
//! normals, and what each speed goal's budget leaves a filter on the adapter.

use super::accuracy::{Report, Row};

impl Report {
    /// The two stated goals, measured: band-limiting against 4x4 supersampling on every
    /// scene (and whether it reaches 8x8), and the cost of analytic normals against central
    /// differences.
    pub fn goals(&self) -> String {
        let mut md = String::new();
        for bench in &self.scenes {
            let scene = bench.name;
            let (Some(b), Some(s)) = (
                self.row(scene, "analytic/bandlimit"),
                self.row(scene, "ss4x4"),
            ) else {
                continue;
            };
            let reached = b.error.dssim <= s.error.dssim && b.error.rmse <= s.error.rmse;
            let speed = b.speedup_over(s);
            let eight = match self.row(scene, "ss8x8") {
                Some(e) if b.error.dssim <= e.error.dssim && b.error.rmse <= e.error.rmse => {
                    "; reaches 8x8"
                }
                Some(_) => "; not 8x8",
                None => "",
            };
            // Where the default is not the fastest way to 4x4's error: the fastest that is.
            let at_four = |r: &&Row| r.error.dssim <= s.error.dssim && r.error.rmse <= s.error.rmse;
            let fastest = self
                .rows
                .iter()
                .filter(|r| r.scene == scene && r.setting.starts_with("analytic/bandlimit"))
                .filter(at_four)
                .max_by(|x, y| x.speedup_over(s).total_cmp(&y.speedup_over(s)));
            let best = match fastest {
                Some(f) if f.setting != b.setting => {
                    let speed = f.speedup_over(s);
                    format!(
                        " Fastest band-limited setting at 4x4's error: {} at {speed:.1}x ({:.2} ms): goal {}.",
                        f.setting,
                        f.timing.best_ms(),
                        if speed >= 5.0 { "met" } else { "missed" }
                    )
                }
                Some(_) => String::new(),
                None => " No band-limited setting reaches 4x4's error.".to_string(),
            };
            let budget = self.bandlimit_budget(scene, s);
            md += &format!(
                "- Band-limiting vs 4x4 supersampling ({scene}): 1 - SSIM {:.4} vs {:.4}, RMSE {:.4} vs {:.4} \
                 ({}), at {:.1}x less time (the median of the rounds' ratios; {:.2} vs {:.2} ms): goal (same error, \
                 >= 5x less time) {}{eight}.{best}{budget}\n",
                b.error.dssim,
                s.error.dssim,
                b.error.rmse,
                s.error.rmse,
                if reached { "error reached" } else { "error not reached" },
                speed,
                b.timing.best_ms(),
                s.timing.best_ms(),
                if reached && speed >= 5.0 { "met" } else { "missed" }
            );
        }
        let mut at_eight = Vec::new();
        let mut measured_eight = 0;
        for bench in &self.scenes {
            let scene = bench.name;
            let (Some(p), Some(s), Some(n)) = (
                self.row(scene, "analytic/prefilter"),
                self.row(scene, "ss4x4"),
                self.row(scene, "analytic/none"),
            ) else {
                continue;
            };
            let reached = p.error.dssim <= s.error.dssim && p.error.rmse <= s.error.rmse;
            // The fastest general-filter setting at 8x8's error, and its time against 8x8's.
            let eight = self.row(scene, "ss8x8").and_then(|e| {
                self.rows
                    .iter()
                    .filter(|r| r.scene == scene && r.setting.starts_with("analytic/prefilter"))
                    .filter(|r| r.error.dssim <= e.error.dssim && r.error.rmse <= e.error.rmse)
                    .max_by(|x, y| x.speedup_over(e).total_cmp(&y.speedup_over(e)))
                    .map(|r| (r, 1.0 / r.speedup_over(e)))
            });
            let eight_text = match eight {
                Some((r, _)) if r.setting == p.setting => "; reaches 8x8".to_string(),
                Some((r, time)) => {
                    format!("; 8x8's error with {} at {time:.2}x 8x8's time", r.setting)
                }
                None => String::new(),
            };
            if eight.is_some() {
                at_eight.push(scene);
            }
            let cost = n.speedup_over(p);
            let budget = self.prefilter_budget(scene, s);
            md += &format!(
                "- The general filter vs 4x4 supersampling ({scene}): 1 - SSIM {:.4} vs {:.4}, RMSE {:.4} vs {:.4} \
                 ({}{eight_text}), at {cost:.1}x the time of point sampling ({:.2} vs {:.2} ms): goal (4x4's error at \
                 <= 1.5x point sampling's time) {}.{budget}\n",
                p.error.dssim,
                s.error.dssim,
                p.error.rmse,
                s.error.rmse,
                if reached { "error reached" } else { "error not reached" },
                p.timing.best_ms(),
                n.timing.best_ms(),
                if reached && cost <= 1.5 { "met" } else { "missed" }
            );
            measured_eight += usize::from(self.row(scene, "ss8x8").is_some());
        }
        if measured_eight > 0 {
            md += &format!(
                "- The general filter at 8x8 supersampling's error (any `pf_grid`): on {} of {measured_eight} scenes{}: \
                 goal (at least three) {}.\n",
                at_eight.len(),
                if at_eight.is_empty() { String::new() } else { format!(" ({})", at_eight.join(", ")) },
                if at_eight.len() >= 3 { "met" } else { "missed" }
            );
        }
        if let Some(ms) = self.prefilter_bake_ms {
            md += &format!(
                "- The general filter's bake (one repeat, 256 x 256 texels and its mip chain, the last scene's): {ms:.1} ms.\n"
            );
        }
        if let Some(c) = &self.normal_cost {
            // Differences inside the frame-to-frame noise say nothing about the goal.
            let verdict = if c.central_ms - c.flat_ms <= 0.05 * c.flat_ms {
                "not measurable here (central differences are not measurably slower than flat)"
            } else if c.ratio() <= 1.0 / 3.0 {
                "met"
            } else {
                "missed"
            };
            md += &format!(
                "- Normal cost ({}, medians of {} interleaved rounds): flat {:.3} ms, analytic {:.3} ms, \
                 central {:.3} ms; extra time analytic / central = {:.2}: goal (<= 1/3) {}.\n",
                c.scene,
                c.rounds,
                c.flat_ms,
                c.analytic_ms,
                c.central_ms,
                c.ratio(),
                verdict
            );
        }
        md
    }

    /// How many times point sampling's time (a single shaded sample a pixel) 4x4
    /// supersampling (`four`) takes on a scene: what the speed goals leave a filter on this
    /// adapter. The goals were set where 4x4 costs about 9x point sampling; a CPU rasteriser's
    /// fixed cost per pixel is large, so there 4x4 costs less against it and the budgets
    /// shrink toward one sample.
    fn four_over_point(&self, scene: &str, four: &Row) -> Option<f64> {
        self.row(scene, "analytic/none")
            .map(|point| point.speedup_over(four))
    }

    /// Band-limiting's budget, a fifth of 4x4's time, against point sampling's.
    fn bandlimit_budget(&self, scene: &str, four: &Row) -> String {
        let Some(ratio) = self.four_over_point(scene, four) else {
            return String::new();
        };
        let budget = ratio / 5.0;
        let verdict = if budget < 1.0 {
            ": under point sampling's own time, which no filter that shades a sample beats"
        } else {
            ""
        };
        format!(
            " Here 4x4 takes {ratio:.1}x point sampling's time, so a fifth of it is {budget:.2}x point \
             sampling's ({:.2} ms){verdict}.",
            four.timing.best_ms() / 5.0
        )
    }

    /// The general filter's budget, 1.5x point sampling's time, against 4x4's.
    fn prefilter_budget(&self, scene: &str, four: &Row) -> String {
        self.four_over_point(scene, four).map_or(String::new(), |ratio| {
            format!(
                " Here 4x4 takes {ratio:.1}x point sampling's time, so the goal asks for 4x4's error in \
                 {:.1}x less than 4x4's time.",
                ratio / 1.5
            )
        })
    }
}

#[cfg(test)]
mod tests {
    use super::super::accuracy::tests::row;
    use super::super::accuracy::{BenchScene, ErrorFigures, Options, Setting};
    use super::*;
    use crate::scene::Scene;

    fn setting_row(scene: &'static str, setting: &str, ms: f64, dssim: f64) -> Row {
        Row {
            scene,
            setting: setting.into(),
            error: ErrorFigures { dssim, rmse: dssim },
            ..row(&[ms])
        }
    }

    fn report(scenes: &[&'static str], rows: Vec<Row>) -> Report {
        Report {
            adapter: "test".into(),
            options: Options {
                scenes: Vec::new(),
                width: 1,
                height: 1,
                warmup: 0,
                frames: 1,
                rounds: 1,
                quick: true,
            },
            scenes: scenes
                .iter()
                .map(|&name| BenchScene {
                    name,
                    description: "",
                    scene: Scene::default(),
                    reference: Setting::new("reference", &[]),
                    extra: Vec::new(),
                })
                .collect(),
            rows,
            normal_cost: None,
            prefilter_bake_ms: None,
        }
    }

    #[test]
    fn the_goals_say_what_their_budget_leaves_on_the_adapter() {
        // On `cpu` 4x4 takes 4.5x point sampling: a fifth of it is under a single sample's
        // time. On `gpu` it takes 12x, and a fifth of it is 2.4 samples.
        let mut rows = Vec::new();
        for (scene, point, four) in [("cpu", 1.0, 4.5), ("gpu", 1.0, 12.0)] {
            rows.push(setting_row(scene, "analytic/none", point, 0.1));
            rows.push(setting_row(scene, "ss4x4", four, 0.01));
            rows.push(setting_row(scene, "analytic/bandlimit", four / 2.0, 0.005));
            rows.push(setting_row(scene, "analytic/prefilter", four, 0.005));
        }
        let goals = report(&["cpu", "gpu"], rows).goals();
        let line = |start: &str| {
            goals
                .lines()
                .find(|l| l.starts_with(start))
                .unwrap_or_else(|| panic!("no line {start} in {goals}"))
                .to_string()
        };
        let cpu = line("- Band-limiting vs 4x4 supersampling (cpu)");
        assert!(
            cpu.contains("4x4 takes 4.5x point sampling's time, so a fifth of it is 0.90x"),
            "{cpu}"
        );
        assert!(
            cpu.contains("(0.90 ms): under point sampling's own time"),
            "{cpu}"
        );
        let gpu = line("- Band-limiting vs 4x4 supersampling (gpu)");
        assert!(
            gpu.contains("a fifth of it is 2.40x point sampling's (2.40 ms)."),
            "{gpu}"
        );
        assert!(!gpu.contains("under point sampling's own time"), "{gpu}");
        let general = line("- The general filter vs 4x4 supersampling (gpu)");
        assert!(
            general.contains("4x4's error in 8.0x less than 4x4's time"),
            "{general}"
        );
    }
}
