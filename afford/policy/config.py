"""How a task is learned online: exploration and task-specific splitting (paper 3.2).

The models mirror the ``learning:`` section of ``configs/tasks/*.yaml``; every key is commented
there. The code defaults equal ``configs/tasks/forage.yaml`` (a test keeps them aligned).
"""

from __future__ import annotations

from typing import Literal

from pydantic import Field, model_validator

from afford.conditions.gaconfig import GAConfig
from afford.config import StrictModel, key_error
from afford.constants import MAX_TASK_EXPERIENCES


class SplitConfig(StrictModel):
    """Task-specific state splitting (paper 3.2)."""

    enabled: bool = Field(True, description="search for splits (acquired representation only)")
    epsilon: float = Field(0.05, gt=0, le=1e6, allow_inf_nan=False,
                           description="bipartition threshold of eq. 13 / 14; (0, 1e6] (rewards "
                                       "are within +-1e6)")
    min_experiences: int = Field(8, ge=2, le=100_000,
                                 description="|E_{a,s}| needed before (s, a) is examined; "
                                             "[2, 100000]")
    min_block: int = Field(3, ge=1, le=100_000, description="experiences each block must hold; "
                                                          "[1, 100000]")
    test: Literal["paper", "grouped"] = Field(
        "paper", description="paper: the best one-test symbol, in-sample coverage over units "
                             "(target object x episode) plus a permutation test; grouped: the "
                             "GA's rule list, episode-grouped out-of-fold coverage")
    alpha: float = Field(0.01, gt=0, lt=1, allow_inf_nan=False,
                         description="test paper: significance level of the permutation test, "
                                     "corrected for the search over features and thresholds; "
                                     "(0, 1)")
    permutations: int = Field(999, ge=19, le=100_000,
                              description="test paper: permutations of the test (p >= 1 / "
                                          "(permutations + 1)); [19, 100000]")
    provisional_alpha: float = Field(
        0.05, ge=0, lt=1, allow_inf_nan=False,
        description="test paper: a covered symbol with alpha < p <= provisional_alpha is split "
                    "provisionally (the agent acts on it) and tested again as its parent's "
                    "experiences grow: confirmed at p <= alpha, merged back when it no longer "
                    "passes; 0: off; [0, 1)")
    grow: bool = Field(True, description="test paper: try the GA's larger rule list when the "
                                         "one-test symbol is significant but short of coverage")
    coverage: float = Field(0.85, gt=0.5, le=1, allow_inf_nan=False,
                            description="classifier coverage needed to split; (0.5, 1]")
    folds: int = Field(5, ge=2, le=100, description="test grouped: cross-validation folds of "
                                                    "the coverage estimate; [2, 100]")
    every: int = Field(5, ge=1, le=100_000, description="search for splits every this many "
                                                        "experiences; [1, 100000]")
    retry_growth: float = Field(1.25, ge=1, le=100, allow_inf_nan=False,
                                description="re-examine a rejected (s, a, kind) once |E_{a,s}| "
                                            "grew by this factor; [1, 100]")
    pooled: bool = Field(True, description="when no state has a split of its own, test an "
                         "action's reward experiences pooled over every state where it both "
                         "paid and did not, and split each state the symbol covers "
                         "(afford.policy.splitter; test paper only)")
    pooled_evidence: bool = Field(True, description="pooled: also pool, as evidence, the states "
                                  "where the action always succeeded and always paid the same, "
                                  "and split each the symbol predicts all of; false: mixed "
                                  "states only")
    decisive: bool = Field(True, description="merge back a split once the greedy policy "
                           "(eq. 8) with it merged is the same in every state (both children "
                           "act as the parent would), reviewed as its parent's experiences grow "
                           "by retry_growth; a symbol merged so is split again only when the "
                           "split would change a greedy action (afford.policy.splitter)")
    max_splits: int = Field(8, ge=0, le=1000, description="upper bound on splits per run; "
                                                          "[0, 1000]")
    #: The split classifier's GA is small and plain: one population, no beam-search starts or
    #: relational tests, no significance rule, one-point crossover (the rule learner's search
    #: before issue 14). Its own choice, not GAConfig's defaults: every figure of
    #: docs/splitting.md was measured with it (configs/learner.yaml says the same).
    ga: GAConfig = Field(default_factory=lambda: GAConfig(
        population=30, generations=30, patience=8, max_rules=2, max_tests=2, init_rules=2,
        rule_penalty=0.02, test_penalty=0.005, refine_every=10, islands=1, beam=0,
        significance=0.0, rule_crossover=0.0))

    @model_validator(mode="after")
    def _provisional_above_alpha(self) -> SplitConfig:
        if 0 < self.provisional_alpha <= self.alpha:
            raise key_error("provisional_alpha", f"expected 0 (off) or a level above alpha "
                                                 f"({self.alpha:g}), got {self.provisional_alpha:g}")
        return self


class PosteriorConfig(StrictModel):
    """Posterior sampling (``explorer: posterior``, :class:`afford.policy.explore.PosteriorExplorer`)."""

    prior_count: float = Field(1.0, gt=0, le=1e6, allow_inf_nan=False,
                               description="total Dirichlet prior mass over the |S| + 1 outcomes "
                                           "of a pair; (0, 1e6]")
    reward_prior: Literal["beta", "pooled", "gaussian"] = Field(
        "pooled", description="beta: Beta(1, 1) on rewards rescaled to [0, 1]; pooled: a Beta of "
                            "strength 2 centred on the pooled reward rate of every experience "
                            "so far; gaussian: known variance, one pseudo-observation at the "
                            "middle of the range")
    untried: Literal["prior", "optimistic"] = Field(
        "prior", description="an untried pair: a draw from the prior, or R_max / (1 - gamma) "
                             "as rmax (try every pair once, sample among tried ones)")
    resample: Literal["episode", "step"] = Field(
        "step", description="draw a new MDP once per episode (PSRL) or after every experience")


class MBIEConfig(StrictModel):
    """MBIE-EB (``explorer: mbie``, :class:`afford.policy.explore.MBIEExplorer`)."""

    beta: float = Field(0.3, ge=0, le=100, allow_inf_nan=False,
                        description="bonus beta * (R_hi - R_lo) / sqrt(n(s, a)) inside the "
                                    "backup; [0, 100]")


class GreedyConfig(StrictModel):
    """The greedy policy (eq. 8) that evaluation measures and ``policy.yaml`` records."""

    pessimism: float = Field(
        0.0, ge=0, le=100, allow_inf_nan=False,
        description="act on a lower-confidence Q: value iteration on the mean reward minus "
                    "pessimism * (R_hi - R_lo) / sqrt(n(s, a)) (untried pairs 0, as the plain "
                    "Q); 0 = the plain Q of eq. 9; [0, 100]")
    memory: Literal["none", "stays", "episode", "loops"] = Field(
        "loops", description="none: the memoryless greedy policy of eq. 8; loops: each time "
                             "the episode came back to a state with nothing gained, L skills "
                             "after it left it, counts as one more experience of the skill it "
                             "left with that came back after L steps, and a skill within "
                             "greedy.near of the best that came back less is taken first "
                             "(afford.policy.greedy); episode: the return counts as a stay of "
                             "one step, ties to the skill that came back least (the rule "
                             "before); stays: only a skill that left the state as it was at "
                             "once")
    unchanged: bool = Field(
        True, description="with a memory: a skill that came back at once, nothing gained, to "
                          "the very feature row it left (acquired representation only) is worth "
                          "0 while the episode sees that row (afford.policy.greedy)")
    near: float = Field(
        0.05, ge=0, le=1, allow_inf_nan=False,
        description="memory loops: after a return, skills whose value is within near * "
                    "(R_hi - R_lo) of the best are taken in the order of fewest returns; [0, 1]")


class LearningConfig(StrictModel):
    """Online learning settings."""

    experiences: int = Field(300, ge=1, le=MAX_TASK_EXPERIENCES,
                             description="task experiences per run; [1, 100000] (shipped: 300, "
                                         "forage-red 1000)")
    epsilon: float = Field(0.0, ge=0, le=1, allow_inf_nan=False,
                           description="share of uniformly random actions; [0, 1]")
    explorer: Literal["rmax", "posterior", "mbie"] = Field(
        "posterior", description="exploration rule, the same for every representation "
                            "(afford.policy.explore): rmax | posterior | mbie")
    bonus: float = Field(0.3, ge=0, le=100, allow_inf_nan=False,
                         description="scale of the exploration bonus (see bonus_kind); [0, 100]")
    bonus_kind: Literal["count", "ucb"] = Field(
        "count", description="count: bonus * R_max / sqrt(n(s, a)) on tried pairs; ucb: "
                             "bonus * (R_hi - R_lo) * sqrt(ln(N(s) + 1) / (n(s, a) + 1)) on every pair")
    once_per_target: bool = Field(
        True, description="the explorer takes a skill at most once per episode from one state on "
                          "one target object (the snapshot's target, the split test's unit) "
                          "while another skill is left (afford.policy.agent.Agent.act)")
    posterior: PosteriorConfig = Field(default_factory=PosteriorConfig)
    mbie: MBIEConfig = Field(default_factory=MBIEConfig)
    split: SplitConfig = Field(default_factory=SplitConfig)
    greedy: GreedyConfig = Field(default_factory=GreedyConfig)
