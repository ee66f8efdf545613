# A model-based baseline (it sees D, C and phi): LQR on the plant linearized at the origin
# (slvsc_torch/baselines/lqr.py); Q and R: null gives identity weights.
_target_: slvsc_torch.baselines.LQRController
output: saturate     # saturate (clip to +/-F_i) | bang_bang (F_i sign(-K x), inside Omega)
Q: null
R: null
