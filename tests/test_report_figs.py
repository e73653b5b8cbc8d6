"""The study reports' figures and wording as a reviewer reads them: ticks, axis labels,
titles, counts and notation (a QA pass of the quick throw and strike reports)."""

from __future__ import annotations



def _summary(scale: float) -> dict:
    return {"summary": {"R_msae": 0.1 * scale, "r_msae": 0.05 * scale, "beta_mae_deg": 2.0 * scale,
                        "alpha_mae_deg": 1.0 * scale}}


def _captured(module, monkeypatch) -> list:
    """The figures ``module`` saves, as matplotlib objects (after they are drawn)."""
    drawn = []
    save = module._save
    monkeypatch.setattr(module, "_save", lambda fig, path: (drawn.append(fig), save(fig, path))[1])
    return drawn


def _visible_labels(axis) -> list[str]:
    lo, hi = sorted(axis.get_view_interval())
    ticks = axis.get_major_ticks() + axis.get_minor_ticks()
    return [t.label1.get_text() for t in ticks if lo <= t.get_loc() <= hi and t.label1.get_text()]


def test_throw_fig8_labels_x_with_the_sizes_trained(tmp_path, monkeypatch):
    # the quick run trains on 2^3, 3^3, 5^3 tuples; the x axis showed 10^1 and 10^2 only
    from dmpmanifold.tasks.throw.study import figures

    sizes = {flight: {m: {str(q): _summary(1 / q) for q in (2, 3, 5)} for m in ("kernel", "dnn", "knn")}
             for flight in ("ballistic", "attenuated")}
    drawn = _captured(figures, monkeypatch)
    figures.plot_sizes(sizes, tmp_path / "fig8.png")
    (fig,) = drawn
    assert len(fig.axes) == 8
    for ax in fig.axes:
        assert _visible_labels(ax.xaxis) == ["8", "27", "125"], ax.get_title()
