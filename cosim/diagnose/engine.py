"""The diagnosis: baseline vs measured data, calibration, candidate extensions, choice.

Errors are RMS of residuals normalised by the sensor noise (1.0 = sensor noise level),
per channel (force, p_gas, p_oil) and overall (root of the mean of the three channels'
mean squares). Held-out error: leave-one-run-out cross-validation (each run judged by a
model calibrated on the other runs). Information criterion (per candidate, relative to
the calibrated baseline): dIC = sum_c Neff_c ln(RSS_c,ext / RSS_c,base) + dk ln(sum Neff_c),
with Neff_c the AR(1) effective sample size of the extended model's residuals in channel
c, so 1 kHz samples are not counted as independent. A cause is named only when the
held-out improvement is larger than the noise explains (z-score of the held-out squared
error difference, with its own effective sample size, above Z_MIN), the relative gain is
at least GAIN_MIN and dIC < IC_MIN; else `none`. A candidate is first fitted with
friction held at the calibrated baseline (stage 1: its own parameter and the pre-charge);
one whose stage-1 dIC does not reach SCREEN_IC is screened out there (no full fit, no
held-out error): on 70 data sets of the independent generator every true effect passed
with stage-1 dIC below -2000 (bench/study_diagnose_coverage.py). The candidates can be
fitted in forked worker processes (``jobs``).
"""
from __future__ import annotations

import time

import numpy as np

from cosim.diagnose.calibrate import CalibrationProblem, FitResult, effective_sample_size, fit, fitted_names, refit_without
from cosim.diagnose.rig import EXTENSIONS, rig_parameters_from_experiment
from cosim.diagnose.uncertainty import analyse

__all__ = ["diagnose", "attach_intervals", "CHANNELS", "Z_MIN", "GAIN_MIN", "IC_MIN", "SCREEN_IC", "DiagnosisResult"]

CHANNELS = ("force", "p_gas", "p_oil")
Z_MIN = 3.0
GAIN_MIN = 0.01
IC_MIN = -10.0
SCREEN_IC = -20.0

# starting values of each extension's own parameter (several starts)
_EXT_STARTS = {
    "gas_heat_transfer": [{"gas_thermal_time_constant_s": 0.3}, {"gas_thermal_time_constant_s": 3.0}],
    "oil_compressibility": [{"oil_gas_fraction": 0.02}, {"oil_gas_fraction": 0.1}],
    "seal_leakage": [{"seal_leak_rate_per_s": 5e-4}],
    "mount_compliance": [{"mount_compliance_m_n": 3e-7}, {"mount_compliance_m_n": 2e-6}],
    "fluid_inertia": [{"fluid_inertia_length_m": 0.5}],
    "pressure_dependent_friction": [{"friction_pressure_gain": 0.5}],
}


# the extension's parameter at (near) the value where it reduces to the baseline
_NESTED = {
    "oil_compressibility": {"oil_gas_fraction": 1e-4},
    "seal_leakage": {"seal_leak_rate_per_s": 1e-6},
    "mount_compliance": {"mount_compliance_m_n": 1e-9},
    "fluid_inertia": {"fluid_inertia_length_m": 1e-3},
    "pressure_dependent_friction": {"friction_pressure_gain": 0.0},
}


def attach_intervals(problem: CalibrationProblem, fr: FitResult, input_noise, seed=0) -> int:
    """Replace fr's values/intervals/identifiable by cosim.diagnose.uncertainty's; returns
    the model runs it cost."""
    a = analyse(problem, fr.u, fr.jac, use=list(fr.use), input_noise=input_noise, seed=seed)
    fr.values, fr.intervals, fr.identifiable, fr.parts = a.values, a.intervals, a.identifiable, a.parts
    return a.model_runs


class DiagnosisResult:
    """Everything the JSON and the report need."""

    def __init__(self, **kw):
        self.__dict__.update(kw)


def _split(r, n):
    return r[:n], r[n:2 * n], r[2 * n:]


def _channel_ms(res_list):
    """Mean squares per channel over a list of per-run normalised residual vectors."""
    out = []
    for c in range(3):
        parts = [_split(r, len(r) // 3)[c] for r in res_list]
        cat = np.concatenate(parts)
        out.append(float(np.mean(cat * cat)))
    return out


def _err(ms):
    return float(np.sqrt(np.mean(ms)))


def _neff_channels(res_list):
    out = []
    for c in range(3):
        parts = [_split(r, len(r) // 3)[c] for r in res_list]
        segs, pos = [], 0
        for p in parts:
            segs.append((pos, pos + len(p)))
            pos += len(p)
        out.append(effective_sample_size(np.concatenate(parts), segs))
    return out


def _ic_delta(base_res, ext_res, dk):
    neff = _neff_channels(ext_res)
    rb = _channel_ms(base_res)
    re = _channel_ms(ext_res)
    d = sum(ne * np.log(max(e, 1e-300) / max(b, 1e-300)) for ne, e, b in zip(neff, re, rb))
    return float(d + dk * np.log(sum(neff))), neff


def _heldout_z(base_ho, ext_ho):
    """z-score of the held-out improvement, mean of d = r_base^2 - r_ext^2 per sample.

    Its standard error uses the effective sample size of the extended model's residuals
    (the noise's correlation), not of d itself: d inherits the model error's slow drift,
    which is the signal being tested, not noise.
    """
    d = np.concatenate([(b * b - e * e) for b, e in zip(base_ho, ext_ho)])
    sd = float(np.std(d))
    if sd == 0.0:
        return 0.0
    segs, pos = [], 0
    for b in base_ho:
        segs.append((pos, pos + len(b)))
        pos += len(b)
    ne = effective_sample_size(np.concatenate(ext_ho), segs)
    return float(np.mean(d) / (sd / np.sqrt(ne)))


def _cross_validate(problem: CalibrationProblem, full: FitResult, n_runs, iterations):
    """Leave-one-run-out: per held-out run, its residuals under a refit to the other runs."""
    ho = []
    for j in range(n_runs):
        u, _ = refit_without(problem, full, j, iterations=iterations)
        ho.append(problem.residuals_per_run(u, full=True)[j])
    return ho


def diagnose(dataset, **kw) -> DiagnosisResult:
    """Run the whole diagnosis on a loaded data set (see _diagnose for the options).

    BLAS runs single-threaded inside: the fits' matrices are tall and thin (36000 x 9),
    where a second BLAS thread gains nothing and, on a loaded machine, made each SVD
    seven times slower (measured: 124 ms against 17 ms).
    """
    from threadpoolctl import threadpool_limits

    with threadpool_limits(limits=1, user_api="blas"):
        return _diagnose(dataset, **kw)


_CTX = None  # the shared inputs of the candidate fits (read by forked workers, not pickled)


def _candidate(ext: str) -> dict:
    """Fit one candidate extension against the calibrated baseline (see the module doc).

    Stage 1: the extension's own parameter(s) and the pre-charge, friction held at the
    calibrated baseline, from several starts (cheap: 2-3 model runs per step). A candidate
    whose stage-1 criterion does not reach SCREEN_IC stops there (``screened``). Stage 2:
    everything together from the best stage-1 point, its intervals, held-out errors.
    """
    c = _CTX
    runs, h, noise, base_fit, n_runs = c["runs"], c["h"], c["noise"], c["base_fit"], c["n_runs"]
    own = [n for n in fitted_names(ext) if n not in fitted_names(None)] + ["gas_precharge_pressure_pa"]
    ps = CalibrationProblem(runs=runs, h=h, base=base_fit.params, noise=noise, extension=ext, names=own)
    st = [base_fit.params.model_copy(update=upd) for upd in ([_NESTED[ext]] if ext in _NESTED else []) + _EXT_STARTS[ext]]
    s1 = fit(ps, starts=st, use=list(range(n_runs)), max_nfev=c["explore_nfev"], explore_nfev=c["explore_nfev"])
    dk = len(fitted_names(ext)) - len(fitted_names(None))
    dic1, _ = _ic_delta(c["base_res"], ps.residuals_per_run(s1.u, full=True), dk)
    out = {"name": ext, "stage1_criterion": dic1, "screened": dic1 >= SCREEN_IC}
    if out["screened"]:
        out.update(fit=s1, residuals=None, heldout=None, heldout_error=None, heldout_channels=None, criterion=dic1,
                   z=None, n_eff=None, model_runs=ps.n_sims)
        return out
    pe = CalibrationProblem(runs=runs, h=h, base=c["nominal"], noise=noise, extension=ext)
    fr = fit(pe, starts=[s1.params], use=list(range(n_runs)), max_nfev=c["fit_nfev"])
    interval_runs = attach_intervals(pe, fr, c["input_noise"])
    ext_res = pe.residuals_per_run(fr.u, full=True)
    ho = _cross_validate(pe, fr, n_runs, c["cv_iterations"]) if n_runs > 1 else ext_res
    dic, neff = _ic_delta(c["base_res"], ext_res, dk)
    ms_ho = _channel_ms(ho)
    out.update(fit=fr, residuals=ext_res, heldout=ho, heldout_error=_err(ms_ho), heldout_channels=ms_ho, criterion=dic,
               z=_heldout_z(c["base_ho"], ho), n_eff=neff, model_runs=pe.n_sims + ps.n_sims + interval_runs)
    return out


def _map_candidates(jobs: int) -> list[dict]:
    """_candidate for every extension, in EXTENSIONS order; over ``jobs`` forked processes."""
    import multiprocessing as mp

    if jobs <= 1 or "fork" not in mp.get_all_start_methods():
        return [_candidate(e) for e in EXTENSIONS]
    from concurrent.futures import ProcessPoolExecutor

    with ProcessPoolExecutor(max_workers=jobs, mp_context=mp.get_context("fork")) as pool:
        return list(pool.map(_candidate, EXTENSIONS))


def _diagnose(dataset, *, progress=None, cv_iterations=2, fit_nfev=25, explore_nfev=10, jobs=1) -> DiagnosisResult:
    """Run the whole diagnosis on a loaded data set (cosim.diagnose.dataset.Dataset).

    jobs: processes for the candidate fits (1: in this process; the results are the same);
    progress: optional callable(str) for log lines; cv_iterations: Gauss-Newton steps of
    each leave-one-run-out refit; fit_nfev: evaluation cap of a full calibration;
    explore_nfev: evaluation cap of each start before the best one is continued.
    Returns a DiagnosisResult (see as_json in cosim.diagnose.report).
    """
    t0 = time.perf_counter()
    say = progress or (lambda s: None)
    exp = dataset.experiment
    runs = dataset.runs
    h = dataset.h
    nominal = rig_parameters_from_experiment(exp)
    noise = (exp.sensor_noise_std.force_n, exp.sensor_noise_std.pressure_pa)
    n_runs = len(runs)

    # 1) nominal baseline
    pb = CalibrationProblem(runs=runs, h=h, base=nominal, noise=noise)
    nominal_res = pb.residuals_per_run(pb.u_of(nominal), full=True)
    # 2) calibrated baseline, several starts (friction is the multimodal part)
    starts = [nominal]
    for s in (0.5, 2.0):
        starts.append(nominal.model_copy(update={"lugre_fs": nominal.lugre_fs * s, "lugre_fc": nominal.lugre_fc * s,
                                                 "lugre_sigma1": nominal.lugre_sigma1 * s}))
    base_fit = fit(pb, starts=starts, use=list(range(n_runs)), max_nfev=fit_nfev, explore_nfev=explore_nfev)
    input_noise = (exp.sensor_noise_std.displacement_m, exp.sensor_noise_std.velocity_m_s)
    interval_runs = attach_intervals(pb, base_fit, input_noise)
    calib_runs = pb.n_sims
    say(f"baseline calibrated: cost {base_fit.cost:.4g}, {pb.n_sims} model runs")
    base_res = pb.residuals_per_run(base_fit.u, full=True)
    base_ho = _cross_validate(pb, base_fit, n_runs, cv_iterations) if n_runs > 1 else base_res
    say(f"baseline cross-validated: {pb.n_sims} model runs")

    global _CTX
    _CTX = dict(runs=runs, h=h, nominal=nominal, noise=noise, base_fit=base_fit, base_res=base_res, base_ho=base_ho,
                input_noise=input_noise, n_runs=n_runs, fit_nfev=fit_nfev, explore_nfev=explore_nfev,
                cv_iterations=cv_iterations)
    try:
        cands = _map_candidates(jobs)
    finally:
        _CTX = None
    for c in cands:
        tail = (f"held-out {c['heldout_error']:.4g}, dIC {c['criterion']:.4g}, z {c['z']:.3g}" if not c["screened"]
                else "screened out (stage 1 below the bar)")
        say(f"{c['name']}: stage 1 dIC {c['stage1_criterion']:.4g}; {tail}; {c['model_runs']} model runs")

    base_ms_ho = _channel_ms(base_ho)
    base_err = _err(base_ms_ho)
    for c in cands:
        if c["screened"]:
            c["gain"], c["eligible"] = None, False
            continue
        c["gain"] = 1.0 - c["heldout_error"] / base_err if base_err > 0 else 0.0
        c["eligible"] = bool(c["z"] > Z_MIN and c["gain"] > GAIN_MIN and c["criterion"] < IC_MIN)
    eligible = [c for c in cands if c["eligible"]]
    chosen = min(eligible, key=lambda c: c["heldout_error"]) if eligible else None
    total_sims = pb.n_sims + interval_runs + sum(c["model_runs"] for c in cands)
    return DiagnosisResult(
        dataset=dataset, nominal=nominal, nominal_residuals=nominal_res, baseline_fit=base_fit,
        baseline_residuals=base_res, baseline_heldout=base_ho, baseline_heldout_channels=base_ms_ho,
        baseline_heldout_error=base_err, candidates=cands, chosen=chosen,
        cause=chosen["name"] if chosen else "none", model_runs=total_sims, calibration_model_runs=calib_runs,
        runs_simulated=total_sims * n_runs, wall_time_s=time.perf_counter() - t0, noise=noise,
    )
