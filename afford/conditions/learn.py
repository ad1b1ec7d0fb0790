"""Learning the outcome conditions from logged experiences, and the internal state (eq. 3-6).

For each skill a of a world (its declared ``skills``, in order) two rule lists are evolved by the
GA over the world's declared feature language: the outcome predictor C_a^pre on (source
snapshot, outcome) of a's experiences (eq. 4), the outcome indicator C_a^ind on (destination
snapshot, outcome) (eq. 3); then chance conjuncts are pruned and noisy thresholds get an
undetermined band (:mod:`afford.conditions.bands`, switched by the config).

The internal state of a snapshot is the vector of all 2n condition values (eq. 5-6), written as
a string over ``1`` / ``0`` / ``u`` in the order a1.pre a1.ind a2.pre a2.ind ... of the skills
(foraging: find.pre find.ind goto.pre goto.ind pick.pre pick.ind drop.pre drop.ind).

Accuracy (as stored in ``conditions.yaml`` and printed)
    Over a set of samples with predictions: ``accuracy`` = correct definite predictions /
    definite predictions (null when every prediction is undetermined); ``undetermined`` = share
    of samples predicted undetermined; ``error`` (misclassification) = wrong definite
    predictions / all samples. So ``1 = accuracy * (1 - undetermined) + error + undetermined``.

Held-out split: per action, a seeded random share ``held_out`` of that action's experiences is
kept out of training, used only for the held-out numbers and the convergence curves. No file
I/O here: ``afford/learn_conditions.py`` reads logs, writes ``conditions.yaml``, draws Figure 1.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from pydantic import Field

from afford.conditions.bands import NoisyBoundaries, add_bands, prune_chance_tests
from afford.conditions.features import FeatureLanguage
from afford.conditions.ga import evolve
from afford.conditions.gaconfig import GAConfig
from afford.conditions.rules import UNDETERMINED, RuleFormatError, RuleList
from afford.conditions.stream import OUTCOME_CLASSES, SkillFeatures
from afford.config import dump_config
from afford.constants import MAX_SEED
from afford.errors import AffordError
from afford.types import CONDITION_CHARS, Experience

FORMAT, VERSION = "afford.conditions", 1
KINDS: tuple[str, ...] = ("pre", "ind")
Progress = Callable[[str], None]  # called with a short description after each condition


def condition_names(skills: Sequence[str]) -> tuple[str, ...]:
    """Condition names in internal-state order (eq. 6): ``a.pre a.ind`` per skill a."""
    return tuple(f"{a}.{k}" for a in skills for k in KINDS)

CONVERGENCE_SIZES: tuple[int, ...] = (10, 20, 50, 100, 200, 500, 1000, 2000, 5000, 10000, 20000,
                                      50000, 100000)
ACCURACY_DEFINITION = (
    "accuracy = correct definite predictions / definite predictions; "
    "undetermined = share predicted undetermined; error = wrong definite predictions / all"
)


class ConditionsFileError(AffordError):
    """A conditions.yaml file is malformed or incompatible."""


class ConditionsConfig(NoisyBoundaries):
    """Settings of ``afford learn-conditions`` (configs/conditions.yaml); the options of the
    steps after the GA (``prune_alpha``, ``band_*``) come from :class:`NoisyBoundaries`."""

    ga: GAConfig = Field(default_factory=GAConfig, description="genetic algorithm settings")
    held_out: float = Field(
        0.2, ge=0, le=0.7, allow_inf_nan=False, description="share of each action's experiences "
        "kept out of training; [0, 0.7]: every action with >= 2 experiences keeps training data"
    )
    tau: float = Field(
        0.9, ge=0.5, le=1, allow_inf_nan=False,
        description="purity threshold: a region whose majority outcome share is below tau is "
                    "labelled undetermined (0.5 disables undetermined); [0.5, 1]",
    )
    seed: int = Field(0, ge=0, le=MAX_SEED,
                      description="seed of the held-out split and the GA; [0, 2^63 - 1]")


@dataclass
class Scores:
    """Accuracy numbers of one condition on one set (see the module docstring)."""
    n: int  # samples
    accuracy: float | None  # correct / definite predictions
    undetermined: float  # share predicted undetermined
    error: float  # wrong definite predictions / all

    def to_dict(self) -> dict[str, Any]:
        return {"n": self.n,
                "accuracy": None if self.accuracy is None else round(self.accuracy, 6),
                "undetermined": round(self.undetermined, 6), "error": round(self.error, 6)}

    @staticmethod
    def of(pred: np.ndarray, outcome: np.ndarray) -> Scores:
        n = int(pred.size)
        if n == 0:
            return Scores(0, None, 0.0, 0.0)
        und = pred == UNDETERMINED
        definite = int(np.count_nonzero(~und))
        correct = int(np.count_nonzero((pred == outcome) & ~und))
        return Scores(n, correct / definite if definite else None, float(np.count_nonzero(und)) / n,
                      (definite - correct) / n)

    @staticmethod
    def from_dict(d: Any, key: str) -> Scores:
        if not isinstance(d, dict):
            raise ValueError(f"key '{key}': expected a mapping with n, accuracy, undetermined, "
                             f"error, got {type(d).__name__}")
        try:
            acc = d.get("accuracy")
            return Scores(int(d.get("n", 0)), None if acc is None else float(acc),
                          float(d.get("undetermined", 0.0)), float(d.get("error", 0.0)))
        except (TypeError, ValueError):
            raise ValueError(f"key '{key}': expected numbers for n, accuracy, undetermined, "
                             f"error") from None


@dataclass
class Condition:
    """One learned condition: its rule list and how well it does."""

    name: str
    rule_list: RuleList
    train: Scores
    held_out: Scores

    action = property(lambda self: self.name.split(".")[0])  # "find" of "find.pre"
    kind = property(lambda self: self.name.split(".")[1])  # "pre" of "find.pre"


@dataclass
class Conditions:
    """The 2n learned conditions (eq. 5-6) and their provenance."""

    conditions: dict[str, Condition]
    skills: tuple[str, ...]
    language: FeatureLanguage
    world: str  # the world kind whose skills and language these are
    seed: int | None = None
    config: dict[str, Any] = field(default_factory=dict)
    sources: list[dict[str, Any]] = field(default_factory=list)

    def __post_init__(self) -> None:
        names = condition_names(self.skills)
        if tuple(self.conditions) != names:
            raise ValueError(f"conditions: expected {list(names)} in this order, "
                             f"got {list(self.conditions)}")
        # region -> state char tables, for vectorised state strings (and one row at a time)
        self._row_chars = [([CONDITION_CHARS[str(v)] for v in c.rule_list.region_labels],
                            c.rule_list) for c in self.conditions.values()]
        self._chars = [np.array(chars) for chars, _ in self._row_chars]

    # -- applying ------------------------------------------------------------------------------
    def values(self, snapshot: Any) -> dict[str, str]:
        """Condition name -> success / failure / undetermined for one snapshot."""
        X = self.language.featurize([snapshot])
        return {n: str(c.rule_list.predict(X)[0]) for n, c in self.conditions.items()}

    def state(self, snapshot: Any) -> str:
        """The internal-state string of one snapshot, e.g. ``11110011`` (eq. 6)."""
        return self.state_of_row(self.language.featurize([snapshot])[0].tolist())

    def state_many(self, snapshots: Sequence[Any]) -> list[str]:
        """Internal-state strings of many snapshots (vectorised)."""
        return self.state_of_features(self.language.featurize(snapshots))

    def state_of_features(self, X: np.ndarray) -> list[str]:
        """Internal-state strings from a feature matrix made by the language's featurize."""
        if X.shape[0] == 0:
            return []
        cols = [chars[c.rule_list.regions(X)]
                for chars, c in zip(self._chars, self.conditions.values(), strict=True)]
        out = cols[0]
        for col in cols[1:]:
            out = np.char.add(out, col)
        return out.tolist()

    def state_of_row(self, x: Sequence[float]) -> str:
        """:meth:`state_of_features` of one feature row given as Python floats."""
        return "".join(chars[rl.region_of_row(x)] for chars, rl in self._row_chars)

    # -- plain data (the conditions.yaml format) -----------------------------------------------
    def to_dict(self) -> dict[str, Any]:
        return {
            "format": FORMAT,
            "version": VERSION,
            "world": self.world,
            "actions": list(self.skills),
            "order": list(condition_names(self.skills)),
            "features": list(self.language.names),
            "seed": self.seed,
            "accuracy_definition": ACCURACY_DEFINITION,
            "config": self.config,
            "sources": self.sources,
            "conditions": {
                n: {
                    "text": c.rule_list.lines(),
                    **c.rule_list.to_dict(),
                    "train": c.train.to_dict(),
                    "held_out": c.held_out.to_dict(),
                }
                for n, c in self.conditions.items()
            },
        }

    @staticmethod
    def from_dict(d: Any, skills: Sequence[str], language: FeatureLanguage,
                  source: str = "<data>", *, world: str) -> Conditions:
        """Validate the plain data of a conditions file against a world's skills and language."""
        skills = tuple(skills)
        names = condition_names(skills)
        feature_names = language.names

        def fail(key: str, problem: str) -> ConditionsFileError:
            return ConditionsFileError(f"{source}: key '{key}': {problem}")

        if not isinstance(d, dict):
            raise ConditionsFileError(f"{source}: expected a mapping at the top level, "
                                      f"got {type(d).__name__}")
        if d.get("format") != FORMAT:
            raise fail("format", f"expected {FORMAT!r}, got {d.get('format')!r}")
        if d.get("version") != VERSION:
            raise fail("version", f"expected {VERSION}, got {d.get('version')!r}")
        if d.get("actions") != list(skills):
            raise fail("actions", f"expected {list(skills)} (the skills of world {world!r}), "
                                  f"got {d.get('actions')!r}")
        feats = d.get("features", list(feature_names))
        if not isinstance(feats, list):
            raise fail("features", f"expected a list of feature names, got {type(feats).__name__}")
        for i, name in enumerate(feats):
            if name not in feature_names:
                raise fail(f"features[{i}]", f"unknown feature {name!r}, expected one of "
                                             f"{', '.join(feature_names)}")
        conds = d.get("conditions")
        if not isinstance(conds, dict):
            raise fail("conditions", f"expected a mapping of {', '.join(names)}, "
                                     f"got {type(conds).__name__}")
        for name in conds:
            if name not in names:
                raise fail(f"conditions.{name}", f"unknown condition, expected one of "
                                                 f"{', '.join(names)}")
        out: dict[str, Condition] = {}
        for name in names:
            key = f"conditions.{name}"
            if name not in conds:
                raise fail(key, "missing condition")
            c = conds[name]
            if not isinstance(c, dict):
                raise fail(key, f"expected a mapping, got {type(c).__name__}")
            rl_data = {k: c[k] for k in ("rules", "default") if k in c}
            try:
                rl = RuleList.from_dict(rl_data, language.space, key=key)
                train = Scores.from_dict(c.get("train", {}), f"{key}.train")
                held = Scores.from_dict(c.get("held_out", {}), f"{key}.held_out")
            except RuleFormatError as e:
                raise ConditionsFileError(f"{source}: {e}") from None
            except ValueError as e:
                raise ConditionsFileError(f"{source}: {e}") from None
            out[name] = Condition(name, rl, train, held)
        seed = d.get("seed")
        sources = d.get("sources") or []
        config = d.get("config") or {}
        if not isinstance(sources, list):
            raise fail("sources", f"expected a list, got {type(sources).__name__}")
        if not isinstance(config, dict):
            raise fail("config", f"expected a mapping, got {type(config).__name__}")
        return Conditions(out, skills, language, world, seed if isinstance(seed, int) else None,
                          config, sources)


# -- learning -----------------------------------------------------------------------------------

@dataclass
class _ActionData:
    """Feature matrices and outcomes of one action's experiences, with the held-out split."""

    X: Any  # "pre" -> source features, "ind" -> destination features (a mapping of arrays)
    y: np.ndarray  # outcomes (str)
    train: np.ndarray  # indices, in log order
    held: np.ndarray

    def rows(self, kind: str, idx: np.ndarray) -> np.ndarray:
        """``X[kind][idx]`` (gathered from the feature table for streamed features)."""
        X = self.X
        return X.take(kind, idx) if hasattr(X, "take") else X[kind][idx]


def _split(n: int, held_out: float, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    perm = rng.permutation(n)
    n_held = int(round(held_out * n)) if n >= 2 else 0
    return np.sort(perm[n_held:]), np.sort(perm[:n_held])


def _prepare(experiences: Sequence[Experience], held_out: float, rng: np.random.Generator,
             skills: tuple[str, ...], language: FeatureLanguage) -> dict[str, _ActionData]:
    by_action: dict[str, list[Experience]] = {a: [] for a in skills}
    for e in experiences:
        if e.action not in by_action:
            raise AffordError(f"experience (episode {e.episode}, step {e.step}): action expected "
                              f"one of {', '.join(skills)}, got {e.action!r}")
        if e.outcome not in OUTCOME_CLASSES:
            raise AffordError(f"experience (episode {e.episode}, step {e.step}): outcome expected "
                              f"success or failure, got {e.outcome!r}")
        by_action[e.action].append(e)
    out: dict[str, _ActionData] = {}
    for a in skills:
        exps = by_action[a]
        train, held = _split(len(exps), held_out, rng)
        out[a] = _ActionData(
            X={"pre": language.featurize([e.src for e in exps]),
               "ind": language.featurize([e.dest for e in exps])},
            y=np.array([e.outcome for e in exps], dtype=str),
            train=train, held=held,
        )
    return out


def _prepare_features(features: SkillFeatures, held_out: float,
                      rng: np.random.Generator) -> dict[str, _ActionData]:
    out: dict[str, _ActionData] = {}
    for a, (rows, y) in features.data().items():
        train, held = _split(len(y), held_out, rng)
        out[a] = _ActionData(X=features.gather(rows), y=y, train=train, held=held)
    return out


def _fit(X: np.ndarray, y: np.ndarray, config: ConditionsConfig, rng: np.random.Generator,
         language: FeatureLanguage) -> RuleList:
    rl = evolve(X, y.tolist(), config.ga, rng, space=language.space, tau=config.tau,
                classes=OUTCOME_CLASSES, undetermined_label=UNDETERMINED).rule_list
    if y.size >= config.prune_min:
        rl = prune_chance_tests(rl, X, y, config.prune_alpha, config.prune_rules, config.tau)
    return add_bands(rl, X, y, config.band_tau, config.band_min, config.band_method)


def learn_conditions(experiences: Sequence[Experience], config: ConditionsConfig,
                     rng: np.random.Generator, skills: Sequence[str], language: FeatureLanguage,
                     *, world: str, progress: Progress | None = None) -> Conditions:
    """Learn C_a^pre and C_a^ind for every skill from experiences alone (eq. 3-4)."""
    skills = tuple(skills)
    data = _prepare(experiences, config.held_out, rng, skills, language)
    return _learn(data, config, rng, skills, language, world, progress)


def learn_conditions_from_features(features: SkillFeatures, config: ConditionsConfig,
                                   rng: np.random.Generator, *, world: str,
                                   progress: Progress | None = None) -> Conditions:
    """:func:`learn_conditions` on experiences featurized as they streamed in (same result)."""
    data = _prepare_features(features, config.held_out, rng)
    return _learn(data, config, rng, features.skills, features.language, world, progress)


def _learn(data: dict[str, _ActionData], config: ConditionsConfig, rng: np.random.Generator,
           skills: tuple[str, ...], language: FeatureLanguage, world: str,
           progress: Progress | None) -> Conditions:
    names = condition_names(skills)
    rngs = rng.spawn(len(names))
    conds: dict[str, Condition] = {}
    for name, crng in zip(names, rngs, strict=True):
        a, kind = name.split(".")
        d = data[a]
        Xt = d.rows(kind, d.train)
        rl = _fit(Xt, d.y[d.train], config, crng, language)
        train = Scores.of(rl.predict(Xt), d.y[d.train])
        del Xt  # one matrix at a time: a long log's memory is its feature rows
        conds[name] = Condition(name, rl, train,
                                Scores.of(rl.predict(d.rows(kind, d.held)), d.y[d.held]))
        if progress is not None:
            progress(name)
    return Conditions(conds, skills, language, world, config=dump_config(config))


def convergence(experiences: Sequence[Experience], config: ConditionsConfig,
                rng: np.random.Generator, skills: Sequence[str], language: FeatureLanguage,
                sizes: Sequence[int] = CONVERGENCE_SIZES,
                progress: Progress | None = None) -> list[dict[str, Any]]:
    """Train on growing prefixes of the training experiences, score on a fixed held-out set.

    Returns one row per (condition, training size): misclassification (``error``),
    ``undetermined`` share and ``accuracy`` on the held-out set, and the rule list's text.
    """
    skills = tuple(skills)
    data = _prepare(experiences, config.held_out, rng, skills, language)
    return _convergence(data, config, rng, skills, language, sizes, progress)


def convergence_from_features(features: SkillFeatures, config: ConditionsConfig,
                              rng: np.random.Generator, sizes: Sequence[int] = CONVERGENCE_SIZES,
                              progress: Progress | None = None) -> list[dict[str, Any]]:
    """:func:`convergence` on streamed features (same rows)."""
    data = _prepare_features(features, config.held_out, rng)
    return _convergence(data, config, rng, features.skills, features.language, sizes, progress)


def _convergence(data: dict[str, _ActionData], config: ConditionsConfig,
                 rng: np.random.Generator, skills: tuple[str, ...], language: FeatureLanguage,
                 sizes: Sequence[int], progress: Progress | None) -> list[dict[str, Any]]:
    names = condition_names(skills)
    rngs = rng.spawn(len(names))
    rows: list[dict[str, Any]] = []
    for name, crng in zip(names, rngs, strict=True):
        a, kind = name.split(".")
        d = data[a]
        n_train = d.train.size
        steps = [s for s in sizes if s < n_train] + ([n_train] if n_train else [])
        Xh = d.rows(kind, d.held)
        for s in steps:
            idx = d.train[:s]
            rl = _fit(d.rows(kind, idx), d.y[idx], config, crng, language)
            sc = Scores.of(rl.predict(Xh), d.y[d.held])
            rows.append({"condition": name, "n_train": s, "n_held_out": sc.n,
                         "error": sc.error, "undetermined": sc.undetermined,
                         "accuracy": sc.accuracy, "n_rules": rl.n_rules,
                         "rules": " | ".join(rl.lines())})
        if progress is not None:
            progress(name)
    return rows
