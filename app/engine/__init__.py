"""The episode engine: Algorithms 1 and 2 of the paper as an explicit state machine.

- ``episode``: the ``Episode`` state machine and its ``EpisodeSettings``;
- ``vocabulary``: its words (phases, modes, outcomes, halt reasons), each defined once;
- ``ports``: the typed protocols of what it takes (person side, robot, planner, vision,
  feasible sets, constraints); ``simulated_robot``: the Baxter used without hardware;
- ``events``: the frozen, read-only events it emits; ``payloads``: their plain-JSON parts;
- ``algorithms``: the paper's lines as the console shows them;
- ``response``, ``safety``, ``screens``, ``stillness_text``, ``variants``: the answer to a
  request, the speed and separation monitor, extra screens, the operator's word on stillness,
  and the paper's own choices kept as settings.
"""
