"""Learning the outcome conditions from logged experiences, and the internal state (eq. 3-6).

For each action a (``afford.types.ACTIONS``) two rule lists are evolved by the GA:

- the outcome predictor C_a^pre on (source snapshot, outcome) of a's experiences (eq. 4),
- the outcome indicator C_a^ind on (destination snapshot, outcome) (eq. 3).

The internal state of a snapshot is the vector of all 2n condition values (eq. 5-6), written as
a string over ``1`` / ``0`` / ``u`` in the order find.pre find.ind goto.pre goto.ind pick.pre
pick.ind drop.pre drop.ind.

Accuracy (as stored in ``conditions.yaml`` and printed)
    Over a set of samples with predictions: ``accuracy`` = correct definite predictions /
    definite predictions (null when every prediction is undetermined); ``undetermined`` = share
    of samples predicted undetermined; ``error`` (misclassification) = wrong definite
    predictions / all samples. So ``1 = accuracy * (1 - undetermined) + error + undetermined``.

Held-out split: per action, a seeded random share ``held_out`` of that action's experiences is
kept out of training and used only for the held-out numbers (and the convergence curves).
"""

from __future__ import annotations

import csv
import hashlib
import io
import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from pydantic import Field

from afford.conditions.features import FEATURE_NAMES, SNAPSHOT_SPACE, featurize
from afford.conditions.ga import GAConfig, evolve
from afford.conditions.rules import UNDETERMINED, RuleFormatError, RuleList
from afford.config import StrictModel, dump_config, load_yaml
from afford.errors import AffordError, ConfigError
from afford.io import write_text, write_yaml
from afford.types import ACTIONS, CONDITION_CHARS, Experience, Snapshot

FORMAT = "afford.conditions"
VERSION = 1
KINDS: tuple[str, ...] = ("pre", "ind")
#: Condition names in internal-state order (eq. 6).
CONDITION_NAMES: tuple[str, ...] = tuple(f"{a}.{k}" for a in ACTIONS for k in KINDS)
OUTCOME_CLASSES: tuple[str, ...] = ("failure", "success")
CONVERGENCE_SIZES: tuple[int, ...] = (10, 20, 50, 100, 200, 500, 1000, 2000, 5000, 10000, 20000,
                                      50000, 100000)
ACCURACY_DEFINITION = (
    "accuracy = correct definite predictions / definite predictions; "
    "undetermined = share predicted undetermined; error = wrong definite predictions / all"
)


class ConditionsFileError(AffordError):
    """A conditions.yaml file is malformed or incompatible."""


class ConditionsConfig(StrictModel):
    """Settings of ``afford learn-conditions`` (configs/conditions.yaml)."""

    ga: GAConfig = Field(default_factory=GAConfig, description="genetic algorithm settings")
    held_out: float = Field(
        0.2, ge=0, lt=1, description="share of each action's experiences kept out of training"
    )
    tau: float = Field(
        0.9, ge=0.5, le=1,
        description="purity threshold: a region whose majority outcome share is below tau is "
                    "labelled undetermined (0.5 disables undetermined)",
    )
    seed: int = Field(0, ge=0, description="seed of the held-out split and the GA")


@dataclass
class Scores:
    """Accuracy numbers of one condition on one set (see the module docstring)."""

    n: int
    accuracy: float | None
    undetermined: float
    error: float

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
        return Scores(n, correct / definite if definite else None,
                      float(np.count_nonzero(und)) / n, (definite - correct) / n)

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

    @property
    def action(self) -> str:
        return self.name.split(".")[0]

    @property
    def kind(self) -> str:
        return self.name.split(".")[1]


@dataclass
class Conditions:
    """The 2n learned conditions (eq. 5-6) and their provenance."""

    conditions: dict[str, Condition]
    seed: int | None = None
    config: dict[str, Any] = field(default_factory=dict)
    sources: list[dict[str, Any]] = field(default_factory=list)

    def __post_init__(self) -> None:
        if tuple(self.conditions) != CONDITION_NAMES:
            raise ValueError(f"conditions: expected {list(CONDITION_NAMES)} in this order, "
                             f"got {list(self.conditions)}")
        # region -> state char tables, for vectorised state strings
        self._chars = [
            np.array([CONDITION_CHARS[str(v)] for v in c.rule_list.region_labels])
            for c in self.conditions.values()
        ]

    # -- applying ------------------------------------------------------------------------------
    def values(self, snapshot: Snapshot) -> dict[str, str]:
        """Condition name -> success / failure / undetermined for one snapshot."""
        X = featurize([snapshot])
        return {n: str(c.rule_list.predict(X)[0]) for n, c in self.conditions.items()}

    def state(self, snapshot: Snapshot) -> str:
        """The internal-state string of one snapshot, e.g. ``11110011`` (eq. 6)."""
        return self.state_of_features(featurize([snapshot]))[0]

    def state_many(self, snapshots: Sequence[Snapshot]) -> list[str]:
        """Internal-state strings of many snapshots (vectorised)."""
        return self.state_of_features(featurize(snapshots))

    def state_of_features(self, X: np.ndarray) -> list[str]:
        """Internal-state strings from a feature matrix made by :func:`featurize`."""
        if X.shape[0] == 0:
            return []
        cols = [chars[c.rule_list.regions(X)]
                for chars, c in zip(self._chars, self.conditions.values(), strict=True)]
        out = cols[0]
        for col in cols[1:]:
            out = np.char.add(out, col)
        return out.tolist()

    # -- files ---------------------------------------------------------------------------------
    def to_dict(self) -> dict[str, Any]:
        return {
            "format": FORMAT,
            "version": VERSION,
            "actions": list(ACTIONS),
            "order": list(CONDITION_NAMES),
            "features": list(FEATURE_NAMES),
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

    def save(self, path: Path | str) -> Path:
        """Write YAML atomically (readable text rules and structured data)."""
        header = ("# afford learned outcome conditions (paper eq. 3-6). 'text' is the readable "
                  "form;\n# 'rules' / 'default' are authoritative and are what "
                  "Conditions.load reads.")
        return write_yaml(path, self.to_dict(), header=header)

    @staticmethod
    def from_dict(d: Any, source: str = "<data>") -> Conditions:
        def fail(key: str, problem: str) -> ConditionsFileError:
            return ConditionsFileError(f"{source}: key '{key}': {problem}")

        if not isinstance(d, dict):
            raise ConditionsFileError(f"{source}: expected a mapping at the top level, "
                                      f"got {type(d).__name__}")
        if d.get("format") != FORMAT:
            raise fail("format", f"expected {FORMAT!r}, got {d.get('format')!r}")
        if d.get("version") != VERSION:
            raise fail("version", f"expected {VERSION}, got {d.get('version')!r}")
        if d.get("actions") != list(ACTIONS):
            raise fail("actions", f"expected {list(ACTIONS)} (this afford's action set), "
                                  f"got {d.get('actions')!r}")
        feats = d.get("features", list(FEATURE_NAMES))
        if not isinstance(feats, list):
            raise fail("features", f"expected a list of feature names, got {type(feats).__name__}")
        for i, name in enumerate(feats):
            if name not in FEATURE_NAMES:
                raise fail(f"features[{i}]", f"unknown feature {name!r}, expected one of "
                                             f"{', '.join(FEATURE_NAMES)}")
        conds = d.get("conditions")
        if not isinstance(conds, dict):
            raise fail("conditions", f"expected a mapping of {', '.join(CONDITION_NAMES)}, "
                                     f"got {type(conds).__name__}")
        for name in conds:
            if name not in CONDITION_NAMES:
                raise fail(f"conditions.{name}", f"unknown condition, expected one of "
                                                 f"{', '.join(CONDITION_NAMES)}")
        out: dict[str, Condition] = {}
        for name in CONDITION_NAMES:
            key = f"conditions.{name}"
            if name not in conds:
                raise fail(key, "missing condition")
            c = conds[name]
            if not isinstance(c, dict):
                raise fail(key, f"expected a mapping, got {type(c).__name__}")
            rl_data = {k: c[k] for k in ("rules", "default") if k in c}
            try:
                rl = RuleList.from_dict(rl_data, SNAPSHOT_SPACE, key=key)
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
        return Conditions(out, seed if isinstance(seed, int) else None, config, sources)

    @staticmethod
    def load(path: Path | str) -> Conditions:
        """Read a conditions.yaml (``yaml.safe_load`` only); one-line errors naming the key."""
        p = Path(path)
        if not p.exists():
            raise ConditionsFileError(f"{p}: conditions file not found")
        if p.is_dir():
            q = p / "conditions.yaml"
            if not q.exists():
                raise ConditionsFileError(f"{p}: expected a conditions.yaml file or a run folder "
                                          f"holding one")
            p = q
        try:
            data = load_yaml(p)
        except ConfigError as e:
            raise ConditionsFileError(str(e)) from None
        return Conditions.from_dict(data, str(p))


# -- learning -----------------------------------------------------------------------------------

@dataclass
class _ActionData:
    """Feature matrices and outcomes of one action's experiences, with the held-out split."""

    X: dict[str, np.ndarray]  # "pre" -> source features, "ind" -> destination features
    y: np.ndarray  # outcomes (str)
    train: np.ndarray  # indices, in log order
    held: np.ndarray


def _prepare(experiences: Sequence[Experience], held_out: float,
             rng: np.random.Generator) -> dict[str, _ActionData]:
    by_action: dict[str, list[Experience]] = {a: [] for a in ACTIONS}
    for e in experiences:
        if e.action not in by_action:
            raise AffordError(f"experience (episode {e.episode}, step {e.step}): action expected "
                              f"one of {', '.join(ACTIONS)}, got {e.action!r}")
        if e.outcome not in OUTCOME_CLASSES:
            raise AffordError(f"experience (episode {e.episode}, step {e.step}): outcome expected "
                              f"success or failure, got {e.outcome!r}")
        by_action[e.action].append(e)
    out: dict[str, _ActionData] = {}
    for a in ACTIONS:
        exps = by_action[a]
        n = len(exps)
        perm = rng.permutation(n)
        n_held = int(round(held_out * n)) if n >= 2 else 0
        held = np.sort(perm[:n_held])
        train = np.sort(perm[n_held:])
        out[a] = _ActionData(
            X={"pre": featurize([e.src for e in exps]), "ind": featurize([e.dest for e in exps])},
            y=np.array([e.outcome for e in exps], dtype=str),
            train=train, held=held,
        )
    return out


def _fit(X: np.ndarray, y: np.ndarray, config: ConditionsConfig,
         rng: np.random.Generator) -> RuleList:
    return evolve(X, y.tolist(), config.ga, rng, space=SNAPSHOT_SPACE, tau=config.tau,
                  classes=OUTCOME_CLASSES, undetermined_label=UNDETERMINED).rule_list


def learn_conditions(experiences: Sequence[Experience], config: ConditionsConfig,
                     rng: np.random.Generator) -> Conditions:
    """Learn C_a^pre and C_a^ind for every action from experiences alone (eq. 3-4)."""
    data = _prepare(experiences, config.held_out, rng)
    rngs = rng.spawn(len(CONDITION_NAMES))
    conds: dict[str, Condition] = {}
    for name, crng in zip(CONDITION_NAMES, rngs, strict=True):
        a, kind = name.split(".")
        d = data[a]
        X = d.X[kind]
        rl = _fit(X[d.train], d.y[d.train], config, crng)
        conds[name] = Condition(
            name, rl,
            Scores.of(rl.predict(X[d.train]), d.y[d.train]),
            Scores.of(rl.predict(X[d.held]), d.y[d.held]),
        )
    return Conditions(conds, config=dump_config(config))


def convergence(experiences: Sequence[Experience], config: ConditionsConfig,
                rng: np.random.Generator,
                sizes: Sequence[int] = CONVERGENCE_SIZES) -> list[dict[str, Any]]:
    """Train on growing prefixes of the training experiences, score on a fixed held-out set.

    Returns one row per (condition, training size): misclassification (``error``),
    ``undetermined`` share and ``accuracy`` on the held-out set, and the rule list's text.
    """
    data = _prepare(experiences, config.held_out, rng)
    rngs = rng.spawn(len(CONDITION_NAMES))
    rows: list[dict[str, Any]] = []
    for name, crng in zip(CONDITION_NAMES, rngs, strict=True):
        a, kind = name.split(".")
        d = data[a]
        X = d.X[kind]
        n_train = d.train.size
        steps = [s for s in sizes if s < n_train] + ([n_train] if n_train else [])
        for s in steps:
            idx = d.train[:s]
            rl = _fit(X[idx], d.y[idx], config, crng)
            sc = Scores.of(rl.predict(X[d.held]), d.y[d.held])
            rows.append({"condition": name, "n_train": s, "n_held_out": sc.n,
                         "error": sc.error, "undetermined": sc.undetermined,
                         "accuracy": sc.accuracy, "n_rules": rl.n_rules,
                         "rules": " | ".join(rl.lines())})
    return rows


def _sha256(path: Path) -> str:
    h = hashlib.sha256()
    with path.open("rb") as f:
        for chunk in iter(lambda: f.read(1 << 20), b""):
            h.update(chunk)
    return h.hexdigest()


def _write_convergence(rows: list[dict[str, Any]], csv_path: Path, png_path: Path) -> None:
    buf = io.StringIO()
    fields = ["condition", "n_train", "n_held_out", "error", "undetermined", "accuracy",
              "n_rules", "rules"]
    w = csv.DictWriter(buf, fieldnames=fields, lineterminator="\n")
    w.writeheader()
    for r in rows:
        w.writerow({k: ("" if r[k] is None else r[k]) for k in fields})
    write_text(csv_path, buf.getvalue())

    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(2, 4, figsize=(16, 7), sharey=True)
    for ax, name in zip(axes.T.ravel(), CONDITION_NAMES, strict=True):
        rs = [r for r in rows if r["condition"] == name]
        if rs:
            n = [r["n_train"] for r in rs]
            ax.plot(n, [r["error"] for r in rs], "o-", label="misclassified")
            ax.plot(n, [r["undetermined"] for r in rs], "s--", label="undetermined")
            ax.set_xscale("log")
        ax.set_title(name)
        ax.set_xlabel("training experiences")
        ax.set_ylim(-0.02, 1.02)
        ax.grid(alpha=0.3)
    axes[0, 0].set_ylabel("share of held-out samples")
    axes[1, 0].set_ylabel("share of held-out samples")
    axes[0, 0].legend()
    fig.suptitle("Convergence of the outcome conditions (cf. paper Figure 1)")
    fig.tight_layout()
    bio = io.BytesIO()
    fig.savefig(bio, format="png", dpi=100)
    plt.close(fig)
    from afford.io import write_bytes

    write_bytes(png_path, bio.getvalue())


def conditions_table(conds: Conditions) -> Any:
    """A rich table of each condition's rules and accuracies."""
    from rich.table import Table

    def pct(v: float | None) -> str:
        return "-" if v is None or (isinstance(v, float) and math.isnan(v)) else f"{100 * v:.1f}%"

    t = Table(title="Learned outcome conditions (acc = correct / definite predictions)")
    t.add_column("condition", no_wrap=True)
    t.add_column("rules", overflow="fold")
    t.add_column("train n, acc", justify="right", no_wrap=True)
    t.add_column("held-out n, acc", justify="right", no_wrap=True)
    t.add_column("undet.", justify="right", no_wrap=True)
    for name, c in conds.conditions.items():
        t.add_row(name, "\n".join(c.rule_list.lines()), f"{c.train.n} {pct(c.train.accuracy)}",
                  f"{c.held_out.n} {pct(c.held_out.accuracy)}", pct(c.held_out.undetermined))
    return t


def run_learn_conditions(config: ConditionsConfig, logs: list[Path], out: Path,
                         seed: int | None = None, convergence: bool = False,
                         console: Any = None) -> Path:
    """``afford learn-conditions``: logs -> conditions.yaml (+ conditions_config.yaml,
    convergence.csv / convergence.png with ``convergence=True``)."""
    from afford.logs import read_log, resolve_log_path

    if not logs:
        raise AffordError("learn-conditions: expected at least one experience log")
    if seed is not None:
        config = config.model_copy(update={"seed": int(seed)})
    experiences: list[Experience] = []
    sources: list[dict[str, Any]] = []
    for lp in logs:
        path = resolve_log_path(lp)
        log = read_log(path)
        experiences.extend(log.experiences)
        sources.append({"path": str(path), "sha256": _sha256(path),
                        "experiences": len(log.experiences), "truncated": bool(log.truncated)})
    if not experiences:
        raise AffordError(f"{logs[0]}: no experiences to learn from")
    out = Path(out)
    conds = learn_conditions(experiences, config, np.random.default_rng(config.seed))
    conds.seed = config.seed
    conds.sources = sources
    conds.save(out)
    write_yaml(out.parent / "conditions_config.yaml", dump_config(config),
               header="# resolved config of afford learn-conditions")
    if console is not None:
        console.print(conditions_table(conds))
        console.print(f"wrote {out}")
    if convergence:
        rows = _convergence_rows(experiences, config)
        _write_convergence(rows, out.parent / "convergence.csv", out.parent / "convergence.png")
        if console is not None:
            console.print(f"wrote {out.parent / 'convergence.csv'} and "
                          f"{out.parent / 'convergence.png'}")
    return out


def _convergence_rows(experiences: Sequence[Experience],
                      config: ConditionsConfig) -> list[dict[str, Any]]:
    return convergence(experiences, config, np.random.default_rng(config.seed))
