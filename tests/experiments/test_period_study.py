"""The z1's period study (experiments/period_study.py): its table, from the JSON it writes."""

from mpci_codegen.experiments import period_study


def test_the_table_gives_every_run_and_its_ratio():
    runs = [
        {"dt": dt, "settling_time": ts, "k_i_scale": s, "nominal MPC": 1e-4, "nominal MPC-I": 1e-5}
        | {"mismatch MPC": 0.1, "mismatch MPC-I": m}
        for dt, ts, s, m in ((0.025, 0.175, 1.0, 0.02), (0.01, 0.1, 2.0, 0.0005))
    ]
    lines = period_study.table({"runs": runs}).splitlines()
    assert len(lines) == 2 + len(runs)
    assert lines[2] == "| 25 | 0.175 | 1 | 0.0001 | 1e-05 | 0.1 | 0.02 | 5 |"
    assert lines[3].startswith("| 10 | 0.1 | 2 |") and lines[3].endswith("| 200 |")
