"""The words of the help's second page, "What am I looking at": COIL, the reward terms, G / A / Δ, the
observation and the colours — written from the running car's own configuration, so every number is the
one this world uses."""

from __future__ import annotations


def _reward_lines(run) -> list[str]:
    r = run.config.reward
    when_finish = "after each lap" if r.finish == "lap" else f"once, when the car finishes all {run.laps_target} laps"
    measure = "heading" if r.smoothness == "heading" else "steering"
    terms = run.step_terms
    why1 = ("0 on most steps: nothing new came into view, no crash, no finish"
            if abs(terms.get("omega1", 0.0)) < 1e-12 else "not 0 this step: a new cone, a crash or the finish")
    return [
        f"Ω1 survival = {r.finish_bonus:g} at the finish − {r.crash_penalty:g} for a crash + {r.new_cone_bonus:g} "
        f"for each cone seen for the first time this lap. It is {why1}.",
        f"Ω2 speed = −{r.time_cost:g} × the time taken, paid {when_finish}: so it stays 0 until then, and a "
        "faster finish costs less.",
        f"Ω3 smoothness = −|θ − θ̄|, θ the car's {measure} and θ̄ its moving average: 0 while the car goes "
        "straight and steady, below 0 whenever it turns.",
        f"Each step's reward is {r.c1:g}·Ω1 + {r.c2:g}·Ω2 + {r.c3:g}·Ω3; the HUD shows the episode's sums and this "
        "step's values.",
    ]


def _observation_lines(run) -> list[str]:
    s = run.config.sensor
    n = s.samples_per_side
    limit = run.config.sim.car.max_steer_deg
    return [
        f"The car sees only the cones within {s.range:.3g} m and ±{s.fov_deg:g}° of its heading (key 1). Through the "
        "cones of each side it fits a cubic spline, its estimate of that boundary (key 3).",
        f"Along each spline it takes {n} equally spaced samples (key 4); each is a distance r (metres) and an "
        f"angle θ from the heading: {2 * n} numbers a side, {4 * n} in all, left side first (numbers 1 to {2 * n}).",
        f"The network reads them normalised to −1 … 1: r as 2r / range − 1 (range {s.range:.3g} m) and θ as "
        f"θ/{s.theta_scale_deg:.3g}°. "
        "O switches the observation panel between raw and normalised values.",
        f"A COIL driver gets one more number per guide ({4 * n + 1} and on): the guide's suggestion / {limit:g}°.",
        "A side with no cone in view is reported at the edge of the view: r = range, θ = ± the half-angle of the view.",
    ]


def concept_sections(run) -> list[tuple[str, list[str]]]:
    """(title, paragraphs) for the concept page, for ``run`` (the focused car)."""
    clock = run.paper_clock
    return [
        ("COIL in two sentences", [
            "A guide policy (here a hand-written driver that steers for the middle of the track) suggests a "
            "steering angle at every step, and COIL simply gives that suggestion to the learning agent as one more "
            "input number.",
            "The agent (PPO, trained on reward alone) learns for itself where following the suggestion pays and "
            "where it can do better, for instance by cutting a corner the guide takes wide.",
        ]),
        ("G, A and Δ", [
            "G (green, dashed, hollow tip): the guide's suggested steering. Green always means a guide.",
            "A (solid, in the driver's colour): the steering the agent chose; Y (violet) when you drive.",
            "Δ = A − G: how far the agent departs from the advice. The strip chart fills the gap between them.",
        ]),
        ("Does the agent listen to its guide?", [
            "Two questions, two measures. Agreement: is the steering the same as the advice (|A − G| within 2°)? "
            "Influence: does the advice move the steering? It is how many degrees A turns when G turns by one "
            "degree, measured at every step: 0 means the agent ignores the advice, 1 that it follows every change.",
            "The listening map (L) colours the path by influence for a COIL driver and by agreement for the others; "
            "Shift+L switches. Measured on the shipped COIL: its steering is within 2° of the advice on only 4 % of "
            "steps, yet it moves about 0.34° per degree of advice, and with the advice's sign flipped it crashed "
            "in all 9 test trials (python main.py study ablation). It departs from its guide and still depends "
            "on it: it uses the advice as information, not as an order.",
        ]),
        ("Driving it yourself", [
            "Hold Left / Right (or A / D) half a second, or press T, to take the wheel from a driver: a tap alone "
            "never takes it. H hands it back. A held key turns the wheel further the longer you hold it; let go "
            "and it comes back to the centre.",
            f"The steering sensitivity is ×{getattr(getattr(run, 'human', None), 'sensitivity', 1.0):g}: the comma key (,) turns it down, the full "
            "stop (.) up, and it is remembered. M steers "
            "with the mouse or touchpad: the pointer left or right of the middle of the road view is the wheel.",
            "A lap is yours when you drove all of it; one the driver drove part of is shared. Your laps in Drive "
            "mode go on the class leaderboard of this computer; X saves your drives as a CSV file.",
        ]),
        ("The reward, term by term", _reward_lines(run)),
        ("The numbers the network sees", _observation_lines(run)),
        ("Drivers and colours", [
            "Each driver has one name and one colour everywhere: COIL orange (PPO with the guide's suggestion in "
            "its input), RL sky blue (PPO without it), OIL magenta (Behavioral Cloning of the guide), You violet, "
            "and the guides green.",
            "Left cones are blue, right cones amber." + (
                f" Lap times also show the paper's clock, {clock:g} × the simulated time." if clock != 1 else ""),
        ]),
    ]
