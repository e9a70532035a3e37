"""The PDF planner beside its baselines on one scenario and seed: runs, then one table."""
from __future__ import annotations

import argparse
import subprocess
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path


from pdf_planner.core.scenario import ScenarioError, default_scenario_path, load_scenario
from pdf_planner.runner.layout import group_size_argument
from pdf_planner.runner.mission import claim_domain


@dataclass(frozen=True)
class RunSpec:
    """One mission of the comparison: its directory name, label and scenario overrides."""

    name: str
    label: str
    assignments: list[str] = field(default_factory=list)


def run_specs(energy_weights: list[float], sampled_draws: int = 20) -> list[RunSpec]:
    """The PDF planner with each attraction, on the paper's, the coupled and the reachable NLP,
    the baselines, the w_E sweep (w_f = 1) and sampled_draws draws of the fleet deployed on
    f*(x, t_0) (pdf_sampled_d<draw>, one row of the report), in running order. Static sensors
    sampled from f*(x, t_0) need no mission: the report computes them beside every run."""
    specs = [
        RunSpec('pdf', 'PDF planner, the scenario\'s attraction (w_f = 1, w_E = 1)',
                ['planner.mode=pdf']),
        RunSpec('paper', 'PDF planner, eq. 15 alone',
                ['planner.mode=pdf', 'planner.attraction=paper']),
        RunSpec('log_density', 'PDF planner, log-density far field',
                ['planner.mode=pdf', 'planner.attraction=log_density']),
        RunSpec('lloyd', 'Lloyd / CVT coverage', ['planner.mode=lloyd']),
        RunSpec('static', 'static, initial positions', ['planner.mode=static']),
        RunSpec('wf0', 'PDF planner, w_f = 0', ['planner.mode=pdf',
                                                'planner.attraction_weight=0']),
        RunSpec('pdf_coupled', 'PDF planner on the coupled NLP (|w_ik - w_i,k-1| <= 0.1)',
                ['planner.mode=pdf', 'optimizer.max_weight_change_per_step=0.1']),
        RunSpec('pdf_reachable', 'PDF planner on the reachable NLP',
                ['planner.mode=pdf', 'optimizer.reachability=true']),
        RunSpec('pdf_reachable_replan', 'PDF planner on the reachable NLP, re-solved hourly '
                'from the fleet\'s positions',
                ['planner.mode=pdf', 'optimizer.reachability=true',
                 'optimizer.replan_period_s=3600']),
        RunSpec('pdf_mission', 'PDF planner on the mission objective (the fleet\'s transit '
                'priced)', ['planner.mode=pdf', 'optimizer.objective=mission']),
        RunSpec('pdf_mission_replan', 'PDF planner on the mission objective, re-solved hourly',
                ['planner.mode=pdf', 'optimizer.objective=mission',
                 'optimizer.replan_period_s=3600']),
        RunSpec('pdf_equal_weights', 'PDF planner on equal weights (the paper\'s Sec. V)',
                ['planner.mode=pdf', 'optimizer.enabled=false']),
        RunSpec('paper_equal_weights', 'PDF planner, eq. 15 alone, on equal weights',
                ['planner.mode=pdf', 'planner.attraction=paper', 'optimizer.enabled=false']),
        RunSpec('wf0_equal_weights', 'PDF planner, w_f = 0, on equal weights',
                ['planner.mode=pdf', 'planner.attraction_weight=0', 'optimizer.enabled=false']),
    ]
    for weight in energy_weights:
        specs.append(RunSpec(f'we_{weight:g}', f'PDF planner, w_E = {weight:g}',
                             ['planner.mode=pdf', f'planner.energy_weight={weight:g}']))
    for draw in range(sampled_draws):
        specs.append(RunSpec(f'pdf_sampled_d{draw:02d}',
                             f'PDF planner deployed on f*(x, 0), draw {draw}',
                             ['planner.mode=pdf', 'fleet.initial_positions=sampled',
                              f'fleet.sampling_draw={draw}']))
    return specs


def run_mission(spec: RunSpec, *, out: Path, scenario: Path, hours: float,
                step_deadline_s: float, planners_per_process: int | str, common: list[str]) -> int:
    """Run one mission through pdf_planner.runner into out/spec.name. An earlier run
    there (the runner refuses a used directory) is moved to out/previous/, out of the report's
    sight but not lost."""
    earlier = out / spec.name
    if earlier.exists():
        kept = out / 'previous' / f'{spec.name}-{time.strftime("%Y%m%dT%H%M%SZ", time.gmtime())}'
        kept.parent.mkdir(exist_ok=True)
        earlier.rename(kept)
        print(f'[compare] {spec.name}: the earlier run there moved to {kept}', flush=True)
    command = [sys.executable, '-m', 'pdf_planner.runner', '--scenario', str(scenario),
               '--hours', f'{hours:g}', '--out', str(out / spec.name),
               '--step-deadline', f'{step_deadline_s:g}',
               '--planners-per-process', str(planners_per_process)]
    for assignment in common + spec.assignments:
        command += ['--set', assignment]
    print(f'[compare] {spec.name}: {spec.label}', flush=True)
    started = time.monotonic()
    code = subprocess.call(command)
    print(f'[compare] {spec.name}: exit {code} after {time.monotonic() - started:.0f} s wall',
          flush=True)
    return code


def parse_arguments(argv: list[str] | None) -> argparse.Namespace:
    """Command-line arguments of scripts/compare.sh."""
    parser = argparse.ArgumentParser(
        prog='compare.sh', description='Run the PDF planner and its baselines on one scenario '
        'and seed, then write the comparison table and figures (pdf_planner.report).')
    parser.add_argument('--scenario', type=Path, default=default_scenario_path())
    parser.add_argument('--hours', type=float, default=2.0,
                        help='simulated hours of every run (default 2; tracks last Delta T)')
    parser.add_argument('--out', type=Path, default=None,
                        help='output directory (default runs/compare-<UTC time>)')
    parser.add_argument('--energy-weights', default='0,4,16,64',
                        help='w_E of the energy sweep besides the pdf run\'s w_E = 1 '
                        '(comma-separated, default 0,4,16,64: the far field\'s pull is as '
                        'strong as the current\'s term at w_E ~ 70)')
    parser.add_argument('--sampled-draws', type=int, default=20,
                        help='draws of the fleet deployed on f*(x, 0) (pdf_sampled_d00, ...; '
                        'default 20), reported as their mean with its standard error')
    parser.add_argument('--only', default='',
                        help='comma-separated run names to (re)run, e.g. pdf,lloyd')
    parser.add_argument('--step-deadline', type=float, default=120.0,
                        help='wall seconds the simulator waits for a planner (large: strict '
                        'lockstep even on a loaded machine)')
    parser.add_argument('--planners-per-process', type=group_size_argument, default='auto',
                        metavar='N|auto',
                        help='planner nodes sharing one process (the runner\'s option; the '
                        'trajectories do not depend on it)')
    parser.add_argument('--set', dest='assignments', action='append', default=[],
                        metavar='KEY=VALUE', help='override a scenario field in every run')
    parser.add_argument('--skip-existing', action='store_true',
                        help='keep runs whose summary.json already exists')
    parser.add_argument('--no-report', action='store_true', help='only run the missions')
    arguments = parser.parse_args(argv)
    if not arguments.hours > 0.0:
        parser.error(f'--hours: must be > 0, got {arguments.hours}')
    if arguments.sampled_draws < 0:
        parser.error(f'--sampled-draws: must be >= 0, got {arguments.sampled_draws}')
    return arguments


def main(argv: list[str] | None = None) -> int:
    """Entry point of scripts/compare.sh."""
    arguments = parse_arguments(argv)
    try:
        weights = [float(text) for text in arguments.energy_weights.split(',') if text.strip()]
    except ValueError:
        print(f'[compare] ERROR: --energy-weights: not numbers: {arguments.energy_weights!r}',
              file=sys.stderr)
        return 2
    try:
        domain = claim_domain(None)     # for the whole comparison; every runner inherits it
    except ValueError as error:
        print(f'[compare] ERROR: {error}', file=sys.stderr, flush=True)
        return 2
    out = arguments.out or Path('runs') / time.strftime('compare-%Y%m%dT%H%M%SZ', time.gmtime())
    out.mkdir(parents=True, exist_ok=True)
    print(f'[compare] ROS_DOMAIN_ID {domain.domain_id}, output in {out}', flush=True)
    only = {name for name in arguments.only.split(',') if name}
    try:
        load_scenario(arguments.scenario, arguments.assignments)
        for spec in run_specs(weights, arguments.sampled_draws):
            if only and spec.name not in only:
                continue
            if arguments.skip_existing and (out / spec.name / 'summary.json').exists():
                print(f'[compare] {spec.name}: kept', flush=True)
                continue
            run_mission(spec, out=out, scenario=arguments.scenario, hours=arguments.hours,
                        step_deadline_s=arguments.step_deadline,
                        planners_per_process=arguments.planners_per_process,
                        common=arguments.assignments)
    except (ScenarioError, ValueError, OSError) as error:
        print(f'[compare] ERROR: {error}', file=sys.stderr, flush=True)
        return 2
    if arguments.no_report:
        return 0
    from pdf_planner.report import main as report_main
    return report_main([str(out)])


if __name__ == '__main__':
    sys.exit(main())
