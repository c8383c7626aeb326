"""`asv-agent sweep`: two worker processes share one SQLite study, with a tiny budget."""

import subprocess
import sys

import optuna


def test_two_workers_share_one_sqlite_study(tmp_path):
    grid = tmp_path / "grid.csv"
    grid.write_text("0,1,1,1,0\n1,1,1,1,1\n1,1,0,1,1\n1,1,1,1,1\n0,1,1,1,0\n")
    storage = f"sqlite:///{tmp_path / 'study.db'}"
    command = [
        sys.executable, "-m", "asv_agent", "sweep", "--grid-csv", str(grid),
        "--trials", "2", "--storage", storage, "--study", "shared", "--preset", "tiny",
        "--epochs-per-trial", "2", "--evaluations-per-trial", "2", "--eval-episodes", "2",
        "--out", str(tmp_path / "runs"),
    ]  # fmt: skip
    workers = [
        subprocess.Popen([*command, "--seed", str(seed)], stdout=subprocess.PIPE, text=True)
        for seed in (1, 2)
    ]
    outputs = [w.communicate(timeout=300)[0] for w in workers]
    assert [w.returncode for w in workers] == [0, 0]
    study = optuna.load_study(study_name="shared", storage=storage)
    assert len(study.trials) == 4  # both workers' trials landed in the one study
    assert {t.state for t in study.trials} <= {
        optuna.trial.TrialState.COMPLETE,
        optuna.trial.TrialState.PRUNED,
    }
    complete = [t for t in study.trials if t.state == optuna.trial.TrialState.COMPLETE]
    assert complete and all(isinstance(t.value, float) for t in complete)
    assert all("best trial" in out or "finished" in out for out in outputs)
    assert {"batch_size", "learning_rate", "network"} <= set(study.trials[0].params)
