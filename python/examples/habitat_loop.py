"""Drive the rememnav agent from a habitat-lab-style loop (a documented sketch).

habitat-sim cannot be installed on our CI machines, so this file is not a test; it shows the
three things that matter, and runs as-is against rememnav's own simulator with `--dry-run`
(which stands in for habitat-sim and checks the frame conversion end to end):

1. Six RGB + six depth sensors on the agent, one per view α = 30, 90, 150, 210, 270, 330
   degrees *clockwise* from the heading: habitat-sim's sensor `orientation` is a rotation about
   +Y (up), counter-clockwise positive, so view α is `[tilt_rad, -radians(α), 0]`.
2. Each step, the agent state (Habitat frame: Y up, −Z forward, quaternion) and the twelve
   arrays become a `rememnav.Observation` with `rememnav.habitat.observation_from_habitat`.
3. The agent's polar action (turn θ counter-clockwise, then move r) becomes Habitat motion:
   here by setting the agent state (turn, then a straight move checked with the navmesh's
   `try_step`); a discrete-action agent would instead repeat `turn_left`/`move_forward`.

    python python/examples/habitat_loop.py --dry-run
"""

import math
import sys

import numpy as np

import rememnav
from rememnav.habitat import VIEW_ANGLES_DEG, observation_from_habitat

WIDTH, HEIGHT, HFOV_DEG = 640, 480, 79.0
CAMERA_HEIGHT_M, TILT_RAD, MAX_DEPTH_M = 0.88, -0.25, 10.0


def habitat_sensor_specs():
    """The habitat-sim sensor specs of the six views (not called with --dry-run)."""
    import habitat_sim  # noqa: PLC0415 (only with habitat)

    specs = []
    for alpha in VIEW_ANGLES_DEG:
        for kind, name in [(habitat_sim.SensorType.COLOR, "rgb"), (habitat_sim.SensorType.DEPTH, "depth")]:
            spec = habitat_sim.CameraSensorSpec()
            spec.uuid = f"{name}_{alpha}"
            spec.sensor_type = kind
            spec.resolution = [HEIGHT, WIDTH]
            spec.hfov = HFOV_DEG
            spec.position = [0.0, CAMERA_HEIGHT_M, 0.0]
            spec.orientation = [TILT_RAD, -math.radians(alpha), 0.0]
            specs.append(spec)
    return specs


def habitat_loop(sim, target, max_steps=40):
    """The loop against a habitat_sim.Simulator `sim` configured with `habitat_sensor_specs()`."""
    agent = rememnav.Agent(target, reasoner=rememnav.OpenAiReasoner("http://localhost:8000/v1"),
                           tagger=rememnav.RamTagger("http://localhost:8001"))
    hab_agent = sim.get_agent(0)
    observations = sim.get_sensor_observations()
    for step in range(max_steps):
        state = hab_agent.get_state()
        obs = observation_from_habitat(
            state.position, state.rotation,
            [observations[f"rgb_{a}"] for a in VIEW_ANGLES_DEG],
            [observations[f"depth_{a}"] for a in VIEW_ANGLES_DEG],
            step=step, hfov_deg=HFOV_DEG, camera_height_m=CAMERA_HEIGHT_M, camera_tilt_rad=TILT_RAD,
            max_depth_m=MAX_DEPTH_M,
        )
        action, record = agent.act(obs)
        if isinstance(action, rememnav.StopAction):
            return step
        # Turn by θ, then move r along the new heading on the navmesh.
        pose = obs.pose
        yaw = pose.yaw_rad + action.theta_rad
        goal = rememnav.Pose(pose.x + action.r_m * math.cos(yaw), pose.y + action.r_m * math.sin(yaw), yaw)
        position, rotation = goal.to_habitat()
        state.position = sim.pathfinder.try_step(state.position, np.array(position, dtype=np.float32))
        import quaternion  # noqa: PLC0415 (numpy-quaternion, a habitat-sim dependency)

        x, y, z, w = rotation
        state.rotation = quaternion.quaternion(w, x, y, z)
        hab_agent.set_state(state)
        observations = sim.get_sensor_observations()
    return max_steps


def dry_run():
    """The same conversion against rememnav's simulator, faking Habitat's arrays: RGBA colour,
    (H, W, 1) depth normalised to [0, 1] and clipped at 10 m, and Habitat-frame poses."""
    episode = rememnav.builtin_episodes(seeds=[2])[0]
    sim = rememnav.Simulator(rememnav.Scene.for_episode(episode))
    agent = rememnav.Agent(episode.object_category)  # the oracle: needs the semantic channel
    obs = sim.reset(episode)
    while not obs.done:
        position, rotation = obs.pose.to_habitat()
        rgba = [np.dstack([v.rgb, np.full(v.rgb.shape[:2], 255, np.uint8)]) for v in obs.views]
        depth = [(np.where(v.depth == 0, MAX_DEPTH_M, v.depth) / MAX_DEPTH_M)[..., None] for v in obs.views]
        mine = observation_from_habitat(position, rotation, rgba, depth, step=obs.step,
                                        max_depth_m=MAX_DEPTH_M, normalized_depth=True)
        assert abs(mine.pose.yaw_rad - obs.pose.yaw_rad) < 1e-9
        # The oracle reads the privileged channel, which Habitat observations do not carry, so
        # the decision uses the simulator's observation; a VLM agent would act on `mine`.
        action, _ = agent.act(obs)
        obs = sim.step(action)
    print("dry run:", sim.metrics())


if __name__ == "__main__":
    if "--dry-run" in sys.argv:
        dry_run()
    else:
        print(__doc__)
