"""`cmdash synth scenario`: world-model scenarios with truth (`cmdash-scenario/1`), one per kind.

Each kind is a short script over the physical world of `sim.World`: where the robot stands and looks,
what happens to the ball, which teammates report it. Kinds (docs/worldmodel.md):

  figure6               the report's Figure 6: a person takes the ball just before the kick; the robot
                        looks where the kick should have gone, then at its chin; a teammate sees where
                        the ball was put
  occluded_roll         a ball rolling behind a robot that stays in view, and out again
  mislocalized_teammate a teammate reports the ball confidently in the wrong place beside a good one
  game_manager          a ball out of play is put back by the game manager while the robot looks elsewhere
  mixed                 a long game: walking, kicks, misses, false balls, latency, distance-growing noise
"""

from __future__ import annotations

import math

import numpy as np

from ..io.scenario import FORMAT, Scenario
from . import sim
from .sim import CHIN_X, Body, Teammate, World, rot, to_field, to_robot

RATE = 30.0
FORWARD_KICK = {"mean": np.array([1800.0, 0.0]), "cov": np.array([[90000.0, 0.0], [0.0, 40000.0]])}
KINDS = ("figure6", "occluded_roll", "mislocalized_teammate", "game_manager", "mixed")


class Script:
    """A scenario kind: override the hooks. Times in s, poses field frame."""

    duration = 10.0
    role = "attacker"

    def __init__(self, rng: np.random.Generator):
        self.rng = rng
        self.world = World(rng)
        self.pose = np.array([0.0, 0.0, 0.0])
        self.mates: list[Teammate] = []
        self.possession = False
        self.loc_err = np.zeros(3)

    def head(self, t: float) -> tuple[float, float]:
        """Pan, tilt (rad) of the head at t."""
        return 0.9 * math.sin(2 * math.pi * t / 4.0), 0.35

    def events(self, t: float, dt: float, step: dict) -> None:
        """Change the world at t; may set step["kick"], step["game"]."""

    def look_at(self, p_field) -> tuple[float, float]:
        r = to_robot(self.pose, p_field)
        d = max(float(np.hypot(*r)), 200.0)
        return float(np.clip(math.atan2(r[1], r[0]), -1.5, 1.5)), float(np.clip(math.atan2(sim.CAMERA_HEIGHT - sim.BALL_R, d), 0.05, 1.1))

    def kick(self, step: dict, name: str = "forward", kick: dict = FORWARD_KICK) -> None:
        """Our robot kicks: the ball at the chin rolls to a displacement drawn from the kick's distribution."""
        disp = self.rng.multivariate_normal(kick["mean"], kick["cov"])
        self.world.kick_to(rot(self.pose[2]) @ disp)
        self.possession = False
        step["kick"] = name


class Figure6(Script):
    duration = 10.0

    def __init__(self, rng):
        super().__init__(rng)
        self.pose = np.array([rng.uniform(-900, -100), rng.uniform(-300, 300), rng.uniform(-0.3, 0.3)])
        self.put = self.pose[:2] + rot(self.pose[2]) @ np.array([-rng.uniform(900, 1400), rng.uniform(900, 1300)])
        mp = self.put + np.array([rng.uniform(-900, -500), rng.uniform(-1000, -700)])
        self.mates = [Teammate(1, "defender", np.array([mp[0], mp[1], math.atan2(*(self.put - mp)[::-1])]))]
        self.possession = True
        self.world.ball = to_field(self.pose, [CHIN_X, 0.0])

    def head(self, t):
        if t < 1.0:
            return 0.0, 0.6
        if t < 3.0:
            return 0.0, 0.3      # where the kick should have sent the ball
        if t < 4.0:
            return 0.0, 1.15     # down at the chin
        return 0.8 * math.sin(2 * math.pi * (t - 4.0) / 4.0), 0.35

    def events(self, t, dt, step):
        w = self.world
        if abs(t - 0.9) < dt / 2:        # a person takes the ball
            w.in_play, self.possession = False, True
        if abs(t - 1.0) < dt / 2:        # the kick, at nothing
            self.possession = False
            step["kick"] = "forward"
        if abs(t - 3.0) < dt / 2:        # ... and puts it down where a teammate sees it
            w.ball, w.vel, w.in_play = self.put.copy(), np.zeros(2), True


class OccludedRoll(Script):
    duration = 14.0

    def __init__(self, rng):
        super().__init__(rng)
        self.pose = np.array([rng.uniform(-1800, -1400), rng.uniform(-300, 300), 0.0])
        self.blocker = np.array([rng.uniform(-200, 200), self.pose[1] + rng.uniform(-150, 150), math.pi / 2])
        self.world.bodies = [Body(self.blocker, "blue")]
        # The point hidden behind the robot, on our line of sight through it.
        cam = to_field(self.pose, [sim.CAMERA_X, 0.0])
        u = (self.blocker[:2] - cam) / np.hypot(*(self.blocker[:2] - cam))
        self.hide = self.blocker[:2] + u * rng.uniform(250, 400)
        self.side = float(rng.choice([-1.0, 1.0]))
        self.world.ball = self.hide + np.array([-u[1], u[0]]) * self.side * rng.uniform(700, 1000)
        self.mates = [Teammate(1, "defender", np.array([self.hide[0] + 900, self.hide[1] - 1300, 2.2]),
                               latency=rng.uniform(0.4, 0.8), range_mm=3000)]
        self.t_roll = (0.5, 6.5)

    def head(self, t):
        return self.look_at(self.blocker[:2])[0], 0.2

    def events(self, t, dt, step):
        w = self.world
        if abs(t - self.t_roll[0]) < dt / 2:
            w.kick_to(self.hide - w.ball)
        if abs(t - self.t_roll[1]) < dt / 2:   # the robot pushes it out the other side, and back later
            u = self.hide - to_field(self.pose, [sim.CAMERA_X, 0.0])
            u /= np.hypot(*u)
            w.kick_to(np.array([u[1], -u[0]]) * self.side * self.rng.uniform(700, 1000))
        if abs(t - 9.5) < dt / 2:
            w.kick_to(self.hide - w.ball)


class MislocalizedTeammate(Script):
    duration = 30.0

    def __init__(self, rng):
        super().__init__(rng)
        self.pose = np.array([rng.uniform(-500, 500), rng.uniform(-400, 400), rng.uniform(-0.5, 0.5)])
        self.world.ball = np.array([rng.uniform(-1500, 1500), rng.uniform(-1000, 1000)])
        off = rot(rng.uniform(0, 2 * math.pi)) @ np.array([rng.uniform(700, 1100), 0.0])
        self.mates = [
            Teammate(1, "defender", np.array([-1800.0, rng.uniform(-600, 600), 0.0]), range_mm=3500),
            Teammate(2, "supporter", np.array([1500.0, rng.uniform(-600, 600), math.pi]), offset=off,
                     turn=rng.uniform(-0.2, 0.2), claimed_sigma=40.0, range_mm=3500),
        ]
        self.next_kick = 2.0
        self.role = "attacker"

    def events(self, t, dt, step):
        if t >= self.next_kick:   # someone else kicks the ball somewhere
            target = np.array([self.rng.uniform(-2000, 2000), self.rng.uniform(-1300, 1300)])
            self.world.kick_to(target - self.world.ball)
            self.next_kick = t + self.rng.uniform(3.0, 6.0)

    def head(self, t):
        return 1.1 * math.sin(2 * math.pi * t / 5.0), 0.3


class GameManager(Script):
    duration = 16.0

    def __init__(self, rng):
        super().__init__(rng)
        side = float(rng.choice([-1.0, 1.0]))
        self.pose = np.array([rng.uniform(-800, 800), side * rng.uniform(300, 700), side * math.pi / 2])
        self.world.ball = self.pose[:2] + np.array([rng.uniform(-300, 300), side * 600])
        self.exit = np.array([self.world.ball[0] + rng.uniform(-500, 500), side * 2300])
        self.side = side
        self.t_out = None
        self.t_back = None
        self.mates = [Teammate(1, "defender", np.array([-2000.0, -side * 800, 0.0]), range_mm=1800)]

    def events(self, t, dt, step):
        w = self.world
        if abs(t - 0.5) < dt / 2:
            w.kick_to(self.exit - w.ball)
        if w.in_play and self.t_out is None and w.out_of_bounds():
            w.in_play, self.t_out = False, t
            w.vel = np.zeros(2)
        if self.t_out is not None and self.t_back is None and t >= self.t_out + 2.0:
            # Put back 1 m from where it left, inside the side line, while the robot looks the other way.
            x = float(np.clip(w.ball[0] - 1000 * np.sign(w.ball[0] or 1), -2400, 2400))
            w.ball, w.vel, w.in_play = np.array([x, self.side * 1400.0]), np.zeros(2), True
            self.t_back = t
            step["game"] = {"ball_replaced_at": [float(v) for v in w.ball]}

    def head(self, t):
        if self.t_out is None:
            return self.look_at(self.world.ball)
        if self.t_back is None or t < self.t_back + 4.0:
            return 1.5, 0.3   # looking left, away from where the ball is put back
        return self.look_at(self.world.ball)


class Mixed(Script):
    duration = 60.0

    def __init__(self, rng):
        super().__init__(rng)
        self.world = World(rng, noise_scale=1.3, miss_rate=0.1, false_rate=0.02)
        self.pose = np.array([rng.uniform(-1500, 0), rng.uniform(-800, 800), 0.0])
        self.world.ball = np.array([rng.uniform(-1000, 1500), rng.uniform(-1000, 1000)])
        self.world.bodies = [Body(np.array([rng.uniform(-2000, 2000), rng.uniform(-1400, 1400), rng.uniform(-3, 3)]),
                                  "blue") for _ in range(3)]
        self.mates = [Teammate(1, "goalie", np.array([-2400.0, 0.0, 0.0]), latency=rng.uniform(0.3, 0.6), range_mm=2200),
                      Teammate(3, "defender", np.array([-1200.0, rng.uniform(-900, 900), 0.0]),
                               latency=rng.uniform(0.3, 0.6))]
        self.world.bodies += [Body(m.pose, "red") for m in self.mates]
        self.hold_until = None
        self.t_out = None

    def _walk(self, dt):
        w = self.world
        if not w.in_play or self.possession:
            return
        r = to_robot(self.pose, w.ball)
        bearing = math.atan2(r[1], r[0])
        self.pose[2] += float(np.clip(bearing, -1.5 * dt, 1.5 * dt))
        if np.hypot(*r) > CHIN_X + 40:
            self.pose[:2] += rot(self.pose[2]) @ np.array([250.0 * dt * max(math.cos(bearing), 0.0), 0.0])

    def events(self, t, dt, step):
        w, rng = self.world, self.rng
        self._walk(dt)
        for b in w.bodies:   # the others wander, and an opponent near the ball may kick it
            b.pose[:2] = np.clip(b.pose[:2] + rng.normal(0, 8, 2), [-2600, -1700], [2600, 1700])
            if b.team == "blue" and w.in_play and not self.possession and np.hypot(*(b.pose[:2] - w.ball)) < 250 \
                    and rng.random() < 0.05:
                w.kick_to(rot(rng.uniform(0, 2 * math.pi)) @ np.array([rng.uniform(800, 2000), 0.0]))
            if b.team == "blue" and rng.random() < 0.01:
                b.pose[:2] += 0.3 * (w.ball - b.pose[:2])
        if w.in_play and not self.possession and np.hypot(*to_robot(self.pose, w.ball) - [CHIN_X, 0]) < 60 \
                and np.hypot(*w.vel) < 300:
            self.possession, self.hold_until = True, t + rng.uniform(0.8, 1.5)
        if self.possession:
            w.ball, w.vel = to_field(self.pose, [CHIN_X, 0.0]), np.zeros(2)
            if t >= self.hold_until:
                self.kick(step)
        if w.in_play and w.out_of_bounds():
            w.in_play, self.t_out, w.vel = False, t, np.zeros(2)
        if self.t_out is not None and t >= self.t_out + 2.0:
            w.ball = np.clip(w.ball, [-2400, -1400], [2400, 1400])
            w.in_play, self.t_out = True, None
            step["game"] = {"ball_replaced_at": [float(v) for v in w.ball]}

    def head(self, t):
        w = self.world
        if self.possession:
            return 0.0, 0.8
        r = to_robot(self.pose, w.ball)
        if w.in_play and abs(math.atan2(r[1], r[0])) < 1.2 and np.hypot(*r) < 3500 and (t % 6.0) < 4.5:
            return self.look_at(w.ball)
        return 1.2 * math.sin(2 * math.pi * t / 3.0), 0.3


SCRIPTS = {"figure6": Figure6, "occluded_roll": OccludedRoll, "mislocalized_teammate": MislocalizedTeammate,
           "game_manager": GameManager, "mixed": Mixed}


def synth_scenario(kind: str, seed: int, seconds: float | None = None) -> Scenario:
    """A scenario of `kind` drawn with `seed`; `seconds` overrides the kind's duration."""
    rng = np.random.default_rng([seed, KINDS.index(kind)])
    sc = SCRIPTS[kind](rng)
    w = sc.world
    dt = 1.0 / RATE
    steps = []
    n = int(round((seconds or sc.duration) * RATE))
    for k in range(n):
        t = k * dt
        step: dict = {"t": round(t, 6)}
        sc.events(t, dt, step)
        w.roll(dt)
        if sc.possession and w.in_play:
            w.ball = to_field(sc.pose, [CHIN_X, 0.0])
        pan, tilt = sc.head(t)
        T = w.camera_T(pan, tilt)
        # Localization error: a slow random walk, a few cm and degrees.
        sc.loc_err = np.clip(sc.loc_err + rng.normal(0, [3.0, 3.0, 0.003]), [-60, -60, -0.05], [60, 60, 0.05])
        step.update({
            "pose": [float(v) for v in sc.pose + sc.loc_err],
            "pose_cov": [[2500.0, 0, 0], [0, 2500.0, 0], [0, 0, 0.0009]],
            "camera_pose": T.tolist(),
            "detections": w.percepts(sc.pose, T),
            "possession": bool(sc.possession),
            "teammates": [w.teammate_message(m, t) for m in sc.mates],
            "truth": {"ball": [float(v) for v in w.ball] if w.in_play else None,
                      "pose": [float(v) for v in sc.pose]},
        })
        steps.append(step)
    camera = w.cam.intrinsics_dict()
    return Scenario(camera, {"team": w.team, "player": 2, "role": sc.role}, {"forward": dict(FORWARD_KICK)},
                    steps, {"kind": kind, "seed": seed, "rate": RATE, "friction_true": w.friction})


__all__ = ["FORMAT", "KINDS", "synth_scenario"]
