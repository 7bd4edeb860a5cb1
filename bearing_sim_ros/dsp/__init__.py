"""Room ``dsp``: the signal-processing library.

Envelope spectra, line amplitudes and SNRs, autocorrelation periods, modulation,
band-pass filters (``analysis``), and the figures drawn from them (``plot``).

May import: numpy, scipy (matplotlib in ``plot``, when drawing). No other room:
the dashboard in ``io`` and the detectors in ``diagnosis`` import it downward.
"""
