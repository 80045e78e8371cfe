import pytest

from hopperflow.radial import R1_DEFAULT
from hopperflow.validation import sun_sundaresan_2012 as reproduce


@pytest.fixture(scope="module")
def rep():
    return reproduce.run()


# spec §3 table (arXiv:1207.1751, mu = 0.3, alpha = 30 deg), each at its printed precision
@pytest.mark.parametrize(
    "quantity, model, published, tol",
    [
        ("V_hat", "no-nsd", 1.550, 0.002),
        ("V_hat", "nsd", 1.867, 0.002),
        ("K_bottom", "no-nsd", 2.1, 0.05),
        ("K_bottom", "nsd", 1.8, 0.05),
        ("f_top", "no-nsd", 0.121, 0.002),
        ("f_top", "nsd", 0.121, 0.002),
        ("f_bottom", "no-nsd", 0.382, 0.002),
        ("f_bottom", "nsd", 0.300, 0.002),
    ],
)
def test_published_values(rep, quantity, model, published, tol):
    assert getattr(rep.main[model], quantity) == pytest.approx(published, abs=tol)


def test_every_row_and_finding(rep):
    assert all(r.ok for r in rep.rows)
    failed = [c.finding for c in rep.checks if not c.passed]
    assert not failed
    assert len(rep.checks) >= 11
    assert rep.ok


def test_r1_inference_brackets_the_default(rep):
    lo, hi = rep.r1.consistent_range
    assert lo < R1_DEFAULT < hi
    assert min(rep.r1.r1_from_nsd, rep.r1.r1_from_no_nsd) < R1_DEFAULT
    assert max(rep.r1.r1_from_nsd, rep.r1.r1_from_no_nsd) > R1_DEFAULT


def test_hgt_gap_is_reported_not_closed(rep):
    # the literal reading (mean of the NSD K) gives 1.899; the paper printed 1.992
    assert rep.hgt_gap == pytest.approx(1.899 - 1.992, abs=5e-4)
    assert rep.hgt_K_paper < rep.main["hgt"].hgt_K
    text = reproduce.format_text(rep)
    assert "gap" in text and "1.992" in text


def test_checks_detect_a_broken_model(rep):
    # with the NSD coefficient a3 flipped, NSD lowers V_hat and raises K: the check must fail
    broken = reproduce.run(params={"a3": 1.3})
    names = {c.finding: c.passed for c in broken.checks}
    assert not names["with NSD, sigma_rr and V_hat are higher and K lower than without"]
    assert not broken.ok
