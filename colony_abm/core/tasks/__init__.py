"""A colony of several tasks: the survey task and the idle robots' multi-task decision."""
