"""The settings of the rule-list GA (:mod:`afford.conditions.ga`), apart from it.

The problem (:mod:`afford.conditions.problem`), the search steps and the GA all read these
settings; a module of its own keeps the imports one-way (tests/test_architecture.py).
"""

from __future__ import annotations

from pydantic import Field, model_validator

from afford.config import StrictModel, key_error


class GAConfig(StrictModel):
    """Settings of the genetic algorithm that evolves one rule list.

    The defaults are the search of issue 14 (islands, beam-search covering starts, the
    significance rule, rule-level crossover), as configs/conditions.yaml sets them. The GA
    before it is ``islands=1, beam=0, significance=0, rule_crossover=0``: the split
    classifier's small GA (:class:`afford.policy.config.SplitConfig`) keeps those as its own
    measured choice.

    Bounds keep one GA run finite (population * generations rule-list evaluations over the
    data, at most 5000 * 10 000); cross-checks: ``elite`` and ``tournament`` <= ``population``,
    elites plus fresh random lists leave room for children, ``init_rules`` <= ``max_rules``.
    """

    population: int = Field(60, ge=4, le=5000,
                            description="rule lists per generation; [4, 5000]")
    generations: int = Field(120, ge=1, le=10_000,
                             description="maximum number of generations; [1, 10000]")
    patience: int = Field(
        30, ge=1, le=10_000,
        description="stop after this many generations without a better best fitness; [1, 10000]"
    )
    tournament: int = Field(3, ge=1, le=5000,
                            description="tournament size of parent selection; [1, population]")
    elite: int = Field(
        2, ge=0, le=5000,
        description="best rule lists copied unchanged to the next generation; [0, population)"
    )
    crossover: float = Field(
        0.6, ge=0, le=1, allow_inf_nan=False,
        description="probability a child is made by crossover; [0, 1]"
    )
    random_share: float = Field(
        0.1, ge=0, le=0.9, allow_inf_nan=False,
        description="share of fresh random rule lists in every generation; [0, 0.9]"
    )
    max_rules: int = Field(10, ge=1, le=100, description="maximum rules per rule list; [1, 100]")
    max_tests: int = Field(4, ge=1, le=50, description="maximum tests per rule; [1, 50]")
    init_rules: int = Field(3, ge=1, le=100, description="maximum rules in a fresh random rule "
                                                         "list; [1, max_rules]")
    rule_penalty: float = Field(0.01, ge=0, le=1, allow_inf_nan=False,
                                description="fitness cost per rule; [0, 1] (the data term of "
                                            "the fitness lies in [-1, 1])")
    test_penalty: float = Field(0.002, ge=0, le=1, allow_inf_nan=False,
                                description="fitness cost per test; [0, 1]")
    refine_every: int = Field(
        10, ge=0, le=10_000,
        description="refine + prune the best rule list every N generations (0: only at the "
                    "end); [0, 10000]",
    )
    islands: int = Field(
        2, ge=1, le=16,
        description="independent populations of `population` rule lists each, with ring "
                    "migration of their best; [1, 16]",
    )
    migrate_every: int = Field(
        10, ge=1, le=10_000,
        description="every N generations each island's best replaces the worst of the next "
                    "island; [1, 10000]",
    )
    beam: int = Field(
        8, ge=0, le=256,
        description="width of the beam search that builds the covering start lists and the "
                    "targeted-covering mutation (0: neither, and no relational tests: the "
                    "pre-issue-14 GA); [0, 256]",
    )
    significance: float = Field(
        1.5, ge=0, le=10, allow_inf_nan=False,
        description="a numeric or relational test is replaced by a boolean one unless it wins "
                    "more than significance * sqrt(changed samples) samples (0: only boolean "
                    "tests with the same mask replace it); [0, 10]",
    )
    rule_crossover: float = Field(
        0.5, ge=0, le=1, allow_inf_nan=False,
        description="share of crossovers that are rule-level (uniform over rules) instead of "
                    "one-point; [0, 1]",
    )

    @model_validator(mode="after")
    def _cross_checks(self) -> GAConfig:
        pop = self.population
        if self.tournament > pop:
            raise key_error("tournament", f"expected <= population ({pop}), got {self.tournament}")
        if self.elite >= pop:
            raise key_error("elite", f"expected < population ({pop}), got {self.elite}")
        n_random = int(round(self.random_share * pop))
        if self.elite + n_random >= pop:
            raise key_error("elite", f"elite + round(random_share * population) must be < "
                                     f"population ({pop}) to leave room for children, got "
                                     f"{self.elite} + {n_random}")
        if self.init_rules > self.max_rules:
            raise key_error("init_rules", f"expected <= max_rules ({self.max_rules}), got "
                                          f"{self.init_rules}")
        return self
