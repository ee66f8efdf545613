# v_i = Wa_i . s/delta (2 weights per actuator): u_i = F_i sign(Wa_i . s/delta), switching on a learned
# combination of surfaces. Learning options (explore, cycles, loss, ...) are at their schema defaults.
model:
  _target_: slvsc_torch.control.actor.SurfaceActor
