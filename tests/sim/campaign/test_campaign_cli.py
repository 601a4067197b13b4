"""``ripplelab campaign`` on a reduced grid."""

import json

from ripplelab.cli import main


def test_campaign_json(capsys):
    rc = main(["campaign", "--json", "--speeds", "0.5", "1.0", "--torques", "1", "5"])
    assert rc == 0
    d = json.loads(capsys.readouterr().out)
    assert d["configurations"][0] == "SIN" and len(d["table"]) == 6
    assert d["induced"]["induced_alpha"] == [0.8, 1.118, 1.118]
    assert d["sensitivity"] is None and d["floor"] is None


def test_campaign_text(capsys):
    rc = main(["campaign", "--speeds", "0.5", "1.0", "--torques", "1", "5"])
    assert rc == 0
    out = capsys.readouterr().out
    assert "TDM*" in out and "Table 7.1" in out and "epsilon" in out


def test_campaign_rejects_one_torque(capsys):
    assert main(["campaign", "--torques", "3"]) == 2
    assert "two torque" in capsys.readouterr().err
