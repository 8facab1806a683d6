#!/usr/bin/python3
"""scikit-learn parity of the C++ gate (issue 3).

Runs `grace eval gate --models ... --folds-out ...` (or reads a dump given
with --folds), then repeats the nested CV in scikit-learn on exactly the
same outer and inner fold indices and the same features and weak labels:

  same-candidates: GridSearchCV over the C++ side's candidate list (the
                   hyper-parameter sets its randomized search drew);
  own-draws:       RandomizedSearchCV with the same distributions and as many
                   candidates, scikit-learn's own random draws (seed 0);
                   lr and svm only.

Deterministic rows (asserted): Pipeline(StandardScaler, estimator) with
class_weight="balanced", LogisticRegression(solver="liblinear") and
SVC(kernel="rbf"), i.e. the same libraries the C++ side calls. Fails (exit 1)
when the same-candidates mean outer-fold balanced accuracy differs from the
C++ one by more than --tolerance (0.02). The own-draws number is printed for
information only: with 30 random candidates, scikit-learn's own seeds alone
move the SVM's nested-CV mean by about 0.02 on MANNERS-DB, so it measures
search luck, not the implementation.

Randomised rows (--models svm_bagging,mlp,mlp_oversampled; reported, not
asserted): BaggingClassifier(SVC(class_weight="balanced")) and
MLPClassifier, the latter behind a RandomOverSampler equivalent for
mlp_oversampled (imbalanced-learn is not a Debian package; ours is its
algorithm: draw minority rows with replacement until the classes are equal,
after the scaler as in the C++ pipeline). Bootstraps and initial weights come
from different random generators, so even a perfect reimplementation differs
by the run-to-run spread; the script runs scikit-learn with --repeats
random_states and prints their range next to the C++ value.

Run with the Debian python (it has sklearn):
  /usr/bin/python3 tests/common/eval/sklearn_parity.py \
      --grace build/tools/grace --data ../shared/data/mannersdb/not_normallized.csv
  /usr/bin/python3 tests/common/eval/sklearn_parity.py --models svm_bagging \
      --grace build/tools/grace --data ../shared/data/mannersdb/not_normallized.csv
"""
import argparse
import json
import os
import subprocess
import sys
import time
import warnings

import numpy as np
from scipy.stats import loguniform
from sklearn.base import BaseEstimator, ClassifierMixin, clone
from sklearn.ensemble import BaggingClassifier
from sklearn.exceptions import ConvergenceWarning
from sklearn.linear_model import LogisticRegression
from sklearn.metrics import balanced_accuracy_score
from sklearn.model_selection import GridSearchCV, RandomizedSearchCV
from sklearn.neural_network import MLPClassifier
from sklearn.pipeline import Pipeline
from sklearn.preprocessing import StandardScaler
from sklearn.svm import SVC

# Must match common/eval/gate_search.cc.
DISTRIBUTIONS = {
    "lr": {"C": loguniform(1e-3, 1e2)},
    "svm": {"C": loguniform(1e-1, 1e2), "gamma": loguniform(3e-3, 1e-1)},
}


DETERMINISTIC = ("lr", "svm")
RANDOMISED = ("svm_bagging", "mlp", "mlp_oversampled")


class RandomOverSampled(BaseEstimator, ClassifierMixin):
    """imbalanced-learn's RandomOverSampler(sampling_strategy="auto") in
    front of `estimator`: the original rows, then minority rows drawn with
    replacement until both classes have the majority's count."""

    def __init__(self, estimator=None, random_state=None):
        self.estimator = estimator
        self.random_state = random_state

    def fit(self, x, y):
        rng = np.random.RandomState(self.random_state)
        classes, counts = np.unique(y, return_counts=True)
        keep = [np.arange(len(y))]
        for c, n in zip(classes, counts):
            rows = np.flatnonzero(y == c)
            keep.append(rows[rng.randint(0, n, size=counts.max() - n)])
        idx = np.concatenate(keep)
        self.estimator_ = clone(self.estimator).fit(x[idx], y[idx])
        self.classes_ = self.estimator_.classes_
        return self

    def predict(self, x):
        return self.estimator_.predict(x)


def estimator(name, random_state=0):
    if name == "lr":
        return LogisticRegression(solver="liblinear", class_weight="balanced", tol=1e-4)
    if name == "svm":
        return SVC(kernel="rbf", class_weight="balanced", tol=1e-3, cache_size=200)
    if name == "svm_bagging":
        return BaggingClassifier(SVC(kernel="rbf", class_weight="balanced", tol=1e-3, cache_size=200),
                                 random_state=random_state)
    if name == "mlp":
        return MLPClassifier(random_state=random_state)
    if name == "mlp_oversampled":
        return RandomOverSampled(MLPClassifier(random_state=random_state), random_state=random_state)
    raise ValueError(name)


def grid_key(name, key):
    """Our hyper-parameter name -> the sklearn pipeline parameter."""
    if name == "svm_bagging" and key in ("C", "gamma"):
        return "clf__estimator__" + key
    if name == "mlp_oversampled":
        return "clf__estimator__" + key
    return "clf__" + key


def grid_value(key, value):
    return tuple(value) if key == "hidden_layer_sizes" else value


def nested_cv(name, x, y, model_dump, own_draws, random_state=0):
    scores = []
    for outer in model_dump["outer_folds"]:
        train = np.array(outer["train"])
        test = np.array(outer["test"])
        position = {g: p for p, g in enumerate(train)}
        inner = [(np.array([position[g] for g in f["train"]]), np.array([position[g] for g in f["test"]]))
                 for f in outer["inner"]]
        pipe = Pipeline([("scale", StandardScaler()), ("clf", estimator(name, random_state))])
        if own_draws:
            dist = {"clf__" + k: v for k, v in DISTRIBUTIONS[name].items()}
            search = RandomizedSearchCV(pipe, dist, n_iter=len(model_dump["candidates"]), cv=inner,
                                        scoring="balanced_accuracy", random_state=0, n_jobs=1)
        else:
            grid = [{grid_key(name, k): [grid_value(k, v)] for k, v in c.items() if k != "aggregation"}
                    for c in model_dump["candidates"]]
            search = GridSearchCV(pipe, grid, cv=inner, scoring="balanced_accuracy", n_jobs=1)
        search.fit(x[train], y[train])
        scores.append(balanced_accuracy_score(y[test], search.predict(x[test])))
    return np.array(scores)


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--grace", help="the grace binary (to produce the fold dump)")
    ap.add_argument("--data", help="MANNERS-DB CSV")
    ap.add_argument("--folds", help="an existing dump from `grace eval gate --folds-out` (skips running grace)")
    ap.add_argument("--work", default="parity_out", help="directory for the dump")
    ap.add_argument("--seed", default="0")
    ap.add_argument("--tolerance", type=float, default=0.02)
    ap.add_argument("--models", default="lr,svm",
                    help="rows to compare: lr,svm (asserted) and/or svm_bagging,mlp,mlp_oversampled (reported)")
    ap.add_argument("--repeats", type=int, default=2,
                    help="scikit-learn random_states 0..N-1 for the randomised rows")
    ap.add_argument("--threads", default="2", help="threads for grace eval gate")
    args = ap.parse_args()
    # MLPClassifier's max_iter=200 often ends before tol is met (as in the C++ side).
    warnings.filterwarnings("ignore", category=ConvergenceWarning)
    wanted = [m for m in args.models.split(",") if m]
    for m in wanted:
        if m not in DETERMINISTIC + RANDOMISED:
            ap.error(f"unknown model {m}")

    folds_path = args.folds
    if not folds_path:
        if not (args.grace and args.data):
            ap.error("give --folds, or --grace and --data")
        if not os.path.exists(args.data):
            # ctest counts exit 77 as skipped (SKIP_RETURN_CODE).
            print(f"SKIPPED: real MANNERS-DB not found at {args.data}", flush=True)
            return 77
        os.makedirs(args.work, exist_ok=True)
        folds_path = os.path.join(args.work, "gate_folds.json")
        cmd = [args.grace, "eval", "gate", "--data", args.data, "--models", ",".join(wanted), "--seed", args.seed,
               "--threads", args.threads, "--folds-out", folds_path]
        print("+", " ".join(cmd), flush=True)
        subprocess.run(cmd, check=True, stdout=sys.stderr)
    with open(folds_path) as f:
        dump = json.load(f)
    x = np.array(dump["features"], dtype=float)
    y = np.array(dump["labels"], dtype=int)

    names = [n for n in wanted if n in dump["models"]]
    if not names:
        print(f"the dump has none of {wanted} (run grace eval gate with --models {args.models})")
        return 1
    failed = False
    deterministic = [n for n in names if n in DETERMINISTIC]
    if deterministic:
        print(f"{'model':<6} {'grace':>8} {'sklearn same candidates':>24} {'sklearn own draws':>18}  |diff|")
    for name in deterministic:
        m = dump["models"][name]
        ours = np.array(m["balanced_accuracy"]["folds"])
        t = time.time()
        same = nested_cv(name, x, y, m, own_draws=False)
        own = nested_cv(name, x, y, m, own_draws=True)
        diff = abs(same.mean() - ours.mean())
        own_diff = abs(own.mean() - ours.mean())
        ok = diff <= args.tolerance
        failed |= not ok
        print(f"{name:<6} {ours.mean():8.4f} {same.mean():24.4f} {own.mean():18.4f}  {diff:.4f} "
              f"{'ok' if ok else 'FAIL'} (own draws differ by {own_diff:.4f}; {time.time() - t:.1f} s)")
        print(f"       per fold grace {np.round(ours, 4).tolist()}  sklearn {np.round(same, 4).tolist()}")
    for name in (n for n in names if n in RANDOMISED):
        m = dump["models"][name]
        ours = np.array(m["balanced_accuracy"]["folds"])
        t = time.time()
        runs = [nested_cv(name, x, y, m, own_draws=False, random_state=r) for r in range(args.repeats)]
        means = [r.mean() for r in runs]
        print(f"{name:<16} grace {ours.mean():.4f}  sklearn same candidates, random_state 0..{args.repeats - 1}: "
              f"{' '.join(f'{v:.4f}' for v in means)} (mean {np.mean(means):.4f}, range "
              f"{min(means):.4f}..{max(means):.4f}); grace - sklearn mean {ours.mean() - np.mean(means):+.4f} "
              f"[reported, not asserted; {time.time() - t:.1f} s]")
        print(f"       per fold grace {np.round(ours, 4).tolist()}")
        for r, run in enumerate(runs):
            print(f"       per fold sklearn random_state {r} {np.round(run, 4).tolist()}")
    if failed:
        print(f"parity FAILED: a difference above {args.tolerance}")
        return 1
    if deterministic:
        print(f"parity ok (tolerance {args.tolerance}) for {', '.join(deterministic)}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
