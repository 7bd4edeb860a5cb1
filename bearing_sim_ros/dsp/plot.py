"""Static figures (matplotlib, imported lazily by the CLI)."""

from __future__ import annotations

from pathlib import Path


from . import analysis

__all__ = ["figure3"]

SETTLE = 0.3   # s discarded as the start-up transient (model.md's recipe)


def figure3(data: dict, config, truth, path: Path) -> None:
    """The paper's Fig. 3 analogue: v_xR over ~50 ms above its envelope spectrum.

    Args:
        data: channels as written to NPZ (``t``, ``right/velocity``, ...).
        config: the run's Config.
        truth: the session's GroundTruth at the end of the run.
        path: output image; the format follows its suffix.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fs = config.sampling.rate
    t = data["t"]
    v = data["right/velocity"][:, 0]
    start = SETTLE if t[-1] - SETTLE > 0.06 else 0.0
    sel = (t >= start) & (t < start + 0.05)
    f = truth.frequencies
    fig, (ax1, ax_hp, ax2) = plt.subplots(3, 1, figsize=(10, 9.5), constrained_layout=True,
                                          height_ratios=(1.0, 0.8, 1.1))
    ms = (t[sel] - t[sel][0]) * 1e3
    ax1.plot(ms, v[sel] * 1e3, lw=0.8, color="C0")
    ax1.set_ylabel(r"$\dot x_R$ (mm/s)")
    fault = ", ".join(f"{fs_.defect.kind} {fs_.defect.diameter * 1e3:g} mm on "
                      f"{fs_.defect.bearing}" for fs_ in truth.faults) or "healthy"
    ax1.set_title(f"Right bearing x velocity at {truth.speed:.0f} rad/s ({fault}); "
                  f"BPFI period {1e3 / f.bpfi:.4f} ms")
    ax1.grid(alpha=0.3)

    # The impacts and their decaying ring-down stand out once the rotor modes are removed.
    from scipy import signal

    lo, hi = analysis.DEFAULT_BAND[0], min(analysis.DEFAULT_BAND[1], 0.45 * fs)
    sos = signal.butter(4, [lo, hi], btype="bandpass", fs=fs, output="sos")
    hp = signal.sosfiltfilt(sos, v - v.mean())
    ax_hp.plot(ms, hp[sel] * 1e3, lw=0.7, color="C4")
    ax_hp.set_ylabel(f"{lo / 1e3:g}-{hi / 1e3:g} kHz band (mm/s)")
    ax_hp.set_xlabel(f"time from t = {t[sel][0]:.3f} s (ms)")
    ax_hp.grid(alpha=0.3)

    after = t >= start
    if after.sum() > fs // 4:
        spec = analysis.envelope_spectrum(v[after], fs)
        fr, amp = spec.window(0.0, max(800.0, 3.5 * f.bpfi))
        ax2.plot(fr, amp * 1e3, lw=0.8, color="k")
        marks = [("f_R", f.shaft, "C2"), ("BPFI", f.bpfi, "C3"),
                 ("BPFI - f_R", f.bpfi - f.shaft, "C1"), ("BPFI + f_R", f.bpfi + f.shaft, "C1")]
        for name, freq, colour in marks:
            snr = analysis.line_snr(spec, freq)
            ax2.axvline(freq, color=colour, ls="--", lw=1.0,
                        label=f"{name} {freq:.2f} Hz ({snr:.0f} dB)")
        ax2.legend(loc="upper right", fontsize=8)
    ax2.set_xlabel("frequency (Hz)")
    ax2.set_ylabel("envelope amplitude (mm/s)")
    ax2.set_title("Envelope spectrum of $\\dot x_R$ (band 1-20 kHz, Hann, x8 zero-pad)")
    ax2.grid(alpha=0.3)
    fig.savefig(path, dpi=110, format=Path(path).suffix.lstrip(".") or "png")
    plt.close(fig)
