"""`mcgd demo`: dataset, training, evaluation under the three shifts, a table and a picture."""

from mcgd_agent.experiments.demo import run_demo


def test_demo_runs_end_to_end_and_reports_every_policy_under_every_shift(tmp_path):
    report = run_demo(tmp_path, episodes=20, steps=3, eval_episodes=2, seed=0)
    header, _, *rows = report.split("\n\n")[0].splitlines()
    assert header == "| mcgd/Spread-v0 | none | attribute | dropout |"
    assert [row.split(" | ")[0] for row in rows] == [
        "| uniform random",
        "| expert behaviour (data)",
        "| BC (3 steps)",
        "| MCGD (3 steps)",
    ]
    assert all(row.count("±") == 3 for row in rows)
    assert (tmp_path / "spread-expert.h5").exists()
    assert (tmp_path / "mcgd-shifts.png").stat().st_size > 10_000
    assert (tmp_path / "scores.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_the_demo_says_when_its_budget_is_why_mcgd_trails_bc():
    from mcgd_agent.experiments.demo import FULL_BUDGET, budget_note

    low, high = {"none": {"mean": 400.0}}, {"none": {"mean": 540.0}}
    assert "MCGD trails BC here because 500 steps are too few" in budget_note(low, high, 500)
    assert budget_note(high, low, 500) == ""
    assert budget_note(low, high, FULL_BUDGET) == ""
