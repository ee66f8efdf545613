# The paper's literal reading: v = Wa . [x, 1].
model:
  _target_: slvsc_torch.control.actor.RawLinearActor
