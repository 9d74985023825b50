//! The report's section on the trust of the estimates: what the consistency monitor saw in each
//! identifying arm, and what each re-identification cost.

use std::fmt::Write;

use crate::estimation::monitor::Reason;
use crate::report::summary::Summary;

pub fn trust_section(m: &mut String, s: &Summary) {
    let _ = writeln!(m, "\n## Trust of the estimates\n");
    let _ = writeln!(
        m,
        "Every estimator runs under the consistency monitor (`estimation/monitor.rs`, \
         `[estimator.monitor]`): the voltage prediction errors normalised by the variance the \
         filter predicts for them, averaged over a sliding window, against the χ² quantile; and \
         each parameter estimate against a plausible range for the cell. A filter is tested once \
         it has run `settle_s`. An estimate named by an episode that is still open at the end is \
         **flagged**: the tables above score it against the truth, but a user without the truth \
         should not take it as a result.\n"
    );
    let _ = writeln!(
        m,
        "| arm | verdict | episodes (from – until s: estimates, why, test value / limit) |"
    );
    let _ = writeln!(m, "|---|---|---|");
    for a in &s.arms {
        let Some(t) = &a.trust else { continue };
        let verdict = if t.flagged_now().is_empty() {
            if t.episodes.is_empty() {
                "ok".to_string()
            } else {
                "cleared".to_string()
            }
        } else {
            let names: Vec<_> = t.flagged_now().iter().map(|q| q.name()).collect();
            format!("**FLAGGED**: {}", names.join(", "))
        };
        const SHOWN: usize = 4;
        let mut eps: Vec<String> = t
            .episodes
            .iter()
            .take(SHOWN)
            .map(|e| {
                let names: Vec<_> = e.estimates.iter().map(|q| q.name()).collect();
                format!(
                    "{:.0} – {}: {}, {} {:.3} / {:.3}",
                    e.from_s,
                    e.until_s.map_or("open".into(), |u| format!("{u:.0}")),
                    names.join(", "),
                    match e.reason {
                        Reason::Inconsistent => "inconsistent (window NIS)",
                        Reason::Implausible => "implausible",
                    },
                    e.value,
                    e.limit
                )
            })
            .collect();
        if t.episodes.len() > SHOWN {
            eps.push(format!("… {} more", t.episodes.len() - SHOWN));
        }
        let _ = writeln!(m, "| `{}` | {verdict} | {} |", a.name, eps.join("; "));
    }
    let reids: Vec<_> = s
        .arms
        .iter()
        .flat_map(|a| a.reidentifications.iter().map(move |r| (&a.name, r)))
        .collect();
    if reids.is_empty() {
        let _ = writeln!(m, "\nNo re-identification ran (`sequencer.reidentify`).");
        return;
    }
    let _ = writeln!(
        m,
        "\nRe-identifications (the SIC supervisor back to step 1 on an alarm in step 3); the \
         extra losses are the arm's over the re-identification's span above the `baseline` \
         arm's (MPC−, the same demand) over the same span:\n"
    );
    let _ = writeln!(
        m,
        "| arm | alarm (s) | back in step 3 after (s) | extra losses (kJ) |"
    );
    let _ = writeln!(m, "|---|---|---|---|");
    for (arm, r) in reids {
        let _ = writeln!(
            m,
            "| `{arm}` | {:.0} | {} | {} |",
            r.alarm_s,
            r.step3_again_s
                .map_or("not by the end".into(), |t| format!("{:.0}", t - r.alarm_s)),
            r.extra_loss_kj.map_or("n/a".into(), |e| format!("{e:+.1}"))
        );
    }
}
