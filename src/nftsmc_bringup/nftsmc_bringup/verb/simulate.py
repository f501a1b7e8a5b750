"""``nftsmc simulate``: the closed loop offline (nftsmc_core.sim), with a report."""
import os

from nftsmc_core.plants import load_plant
from nftsmc_core.sim import simulate

from ..api import CliError
from ..api.arguments import add_scenario_arguments, positive, scenario_params

NAME = 'simulate'
HELP = 'run the closed loop offline and write a report'


def add_arguments(cmd):
    add_scenario_arguments(cmd)
    cmd.add_argument('--duration', type=positive(float), default=10.0,
                     help='simulated seconds (default 10)')


def main(args):
    # matplotlib: only when it is needed
    from nftsmc_analysis.report import tracking_lines, write_run
    params = scenario_params(args)
    try:
        plant = load_plant(params['model'])
    except ValueError as exc:
        raise CliError(str(exc)) from None
    out = args.out or os.path.join('out', f'{plant.name}_{params["law"]}')
    trace = simulate(plant, params, duration=args.duration)
    metrics = write_run(trace, out)
    settle = metrics['settle_time']
    rms = metrics['rms_observer_error_filtered']
    print(f'{plant.name}, law {params["law"]}, {params["rate_hz"]:g} Hz, {args.duration:g} s')
    norm = '|x|' if params['reference'] == 'none' else '|e|'
    print(f'  settle ({norm} < {metrics["settle_threshold"]:g} and staying): '
          + (f'{settle:.3f} s' if settle is not None else f'not within {args.duration:g} s'))
    print(f'  |x(T)| = {metrics["x_final_norm"]:.3e}   max|u| = {metrics["max_abs_u"]:.3f}   '
          f'observer RMS error after {metrics["observer_transient"]:g} s = '
          + ('n/a' if rms is None else f'{rms:.4f}'))
    for line in tracking_lines(metrics, params):
        print(line)
    print(f'  wrote {out}/trace.csv, metrics.json and figures')
    return 0
