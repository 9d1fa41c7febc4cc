"""Evaluation on the envs: the scoring of policies with confidence intervals
(:mod:`~hexrun_gym.eval.evaluate`, :mod:`~hexrun_gym.eval.stats`), the training tasks
(:mod:`~hexrun_gym.eval.tasks`), the best open-loop gaits (:mod:`~hexrun_gym.eval.open_loop`), the
shipped policies (:mod:`~hexrun_gym.eval.pretrained`) and comparison videos
(:mod:`~hexrun_gym.eval.videos`). It imports the envs and the research API, never the command line."""
