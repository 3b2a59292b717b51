//! The report stage's summary tables that the findings stage reads (src/analysis/findings.rs):
//! written by the figures of src/report/figs/, one declaration each.

use super::kind;

crate::table_schema! {
    /// The index of figures, one row each (the figures' own tables follow it).
    pub struct FigureIndex = "figures" in kind::REPORT {
        figure: String,
        title: String,
        /// drawn or skipped.
        status: String,
        /// Why a figure was skipped (empty when drawn).
        note: String,
        /// The figure's cache key.
        key: String,
        /// Its files, comma-separated.
        files: String,
    }
}

crate::table_schema! {
    /// Each agent's final performance (Figs. 4/6).
    pub struct FinalLengths = "final_lengths" in kind::REPORT {
        instance: String,
        group: String,
        /// Mean episode length over the agent's last 100,000 env steps.
        final_mean_length_100k: f64,
        /// The env step its last episode ended at.
        env_steps: u64,
    }
}

crate::table_schema! {
    /// Each agent's §F.1-smoothed learning curve (EWM α = 0.001 on its condition's 200-step grid)
    /// at the first grid point at or past every 100,000 env steps, and at the grid's last point
    /// (`last` true: the paper's "at 3e6" read-out of Figs. 4 and 6).
    pub struct CurveAgents = "curve_agents" in kind::REPORT {
        instance: String,
        group: String,
        env_steps: u64,
        length: f64,
        last: bool,
    }
}

crate::table_schema! {
    /// Per task: agents and the mean loss at the first drawn point and the last update (Fig. 7).
    pub struct AuxLosses = "aux_losses" in kind::REPORT {
        group: String,
        category: String,
        agents: u64,
        start_env_steps: u64,
        start: f64,
        end_env_steps: u64,
        end: f64,
    }
}

crate::table_schema! {
    /// Per agent of a supervised task: its own smoothed loss (Fig. 7's EWM) at the first drawn
    /// update and at its last update.
    pub struct AuxLossAgents = "aux_loss_agents" in kind::REPORT {
        instance: String,
        group: String,
        start: f64,
        end: f64,
    }
}

crate::table_schema! {
    /// The tests against control: one row per condition and phase (Fig. 8's `performance_tests`;
    /// Fig. 15's `fwqp_tests` has the same columns).
    pub struct PerformanceTests = "performance_tests" in kind::REPORT {
        group: String,
        category: String,
        phase: String,
        env_steps: u64,
        agents: u64,
        median: f64,
        mean: f64,
        sd: f64,
        t: Option<f64>,
        p: Option<f64>,
        stars: String,
    }
}

crate::table_schema! {
    /// Each agent's smoothed episode length at Fig. 8's early and late grid points (§F.1), every
    /// condition of the report (FW+QP included).
    pub struct PerformanceAgents = "performance_agents" in kind::REPORT {
        instance: String,
        group: String,
        phase: String,
        env_steps: u64,
        length: f64,
    }
}

crate::table_schema! {
    /// Each agent's fraction per checkpoint and strategy, as its classify input has it (for
    /// spreads over agents).
    pub struct StrategyAgents = "strategy_agents" in kind::REPORT {
        group: String,
        agent: String,
        env_steps: u64,
        class: String,
        fraction: f64,
    }
}

crate::table_schema! {
    /// Fig. 11's intervals: per task, each checkpoint's then the pooled (`env_steps` null).
    pub struct CosineSummary = "cosine_summary" in kind::REPORT {
        task: String,
        name: String,
        env_steps: Option<i64>,
        n: u64,
        mean: f64,
        ci_low: f64,
        ci_high: f64,
    }
}

crate::table_schema! {
    /// Per agent and supervised task name: the mean cosine over all its probed batches, every
    /// checkpoint pooled (Fig. 11).
    pub struct CosineAgents = "cosine_agents" in kind::REPORT {
        task: String,
        name: String,
        agent: String,
        batches: u64,
        mean: f64,
    }
}

crate::table_schema! {
    /// Fig. 12's running mean per reward task and goal-reward count (batches pooled over agents).
    pub struct RewardRunningMean = "reward_running_mean" in kind::REPORT {
        task: String,
        name: String,
        goal_rewards: i64,
        batches: u64,
        mean_cosine: f64,
        running_mean: f64,
    }
}

crate::table_schema! {
    /// Fig. 12 per agent: each reward task's batches at each goal-reward count, their number and
    /// cosine sum, so the running mean can be bootstrapped over agents (the findings' intervals).
    pub struct RewardAgents = "reward_agents" in kind::REPORT {
        task: String,
        name: String,
        agent: String,
        goal_rewards: i64,
        batches: u64,
        sum_cosine: f64,
    }
}

crate::table_schema! {
    /// Per reward task: where its running mean crosses 0 and where it ends (Fig. 12).
    pub struct RewardCrossing = "reward_crossing" in kind::REPORT {
        task: String,
        name: String,
        agents: u64,
        batches: u64,
        zero_crossing: Option<f64>,
        max_goal_rewards: i64,
        final_running_mean: f64,
    }
}

crate::table_schema! {
    /// Per condition and checkpoint, the agent scores' mean and SD over agents (Figs. 13B/14B).
    pub struct RepresentationScores = "representation_scores" in kind::REPORT {
        group: String,
        agents: u64,
        env_steps: u64,
        spatial_mean: f64,
        spatial_sd: f64,
        direction_mean: f64,
        direction_sd: f64,
    }
}

crate::table_schema! {
    /// Each agent's scores per checkpoint and its share of direct episodes there (null without a
    /// classify input), as Figs. 13B/C and 14B/C use them.
    pub struct RepresentationAgents = "representation_agents" in kind::REPORT {
        group: String,
        agent: String,
        env_steps: u64,
        spatial_score: f64,
        direction_score: f64,
        direct: Option<f64>,
    }
}

crate::table_schema! {
    /// The fits of direct-strategy share on agent score (Figs. 13C/14C), one row per score.
    pub struct RepresentationVsDirect = "representation_vs_direct" in kind::REPORT {
        /// The score's column: spatial_score or direction_score.
        score: String,
        agents: u64,
        slope: f64,
        intercept: f64,
        r2: f64,
    }
}

crate::table_schema! {
    /// Fig. 16's bars: each source's spatial fraction per phase.
    pub struct BiologyFractions = "biology_fractions" in kind::REPORT {
        source: String,
        species: String,
        phase: String,
        env_steps: Option<i64>,
        spatial_fraction: f64,
        n: Option<i64>,
    }
}
