"""dmpmanifold end to end: simulate throws, learn the task->meta map, plan a throw, export it.

Run: python examples/quickstart.py   (writes quickstart_out/)
"""

from pathlib import Path

import numpy as np

import dmpmanifold as dm
from dmpmanifold.tasks.throw.adaptation.export import plan_joint_message, write_joint_trajectory, write_trajectory_csv

out = Path("quickstart_out")
out.mkdir(exist_ok=True)

# 1. the forward model: where does the ball land for an endpoint (R, beta, h)?
res = dm.simulate_throws(R=[0.62], beta=[np.deg2rad(8.0)], h=[0.9], flight="ballistic")
print(f"endpoint R 0.62 m, beta 8 deg, h 0.9 m -> lands at r {res.r[0]:.3f} m, alpha {np.rad2deg(res.alpha[0]):.2f} deg")

# 2. a training set (125 factorial throws) and the kernel map of the paper's Eq. 9
train, meta = dm.simulate_dataset("factorial", "ballistic", q=5)
dm.write_table(train, out / "train.csv", meta)
model = dm.TaskMetaMap("kernel").fit(train, info={"data_metadata": meta})

# 3. run time: a landing target -> a throw (or a clear refusal)
adapter = dm.Adapter(model)
plan = adapter.plan(r_m=1.05, alpha_rad=np.deg2rad(3.0), h_m=0.9)
print(f"target r 1.05 m, alpha 3 deg -> endpoint R {plan.R_m:.4f} m, beta {np.rad2deg(plan.beta_rad):.3f} deg; "
      f"predicted landing r {plan.predicted_r_m:.4f} m, alpha {np.rad2deg(plan.predicted_alpha_rad):.3f} deg")
try:
    adapter.plan(r_m=2.5, alpha_rad=0.0, h_m=0.9)
except dm.OutOfManifoldError as exc:
    print(f"r 2.5 m is refused: {exc.reason}; nearest supported target {exc.nearest}")

# 4. what a robot driver takes
write_trajectory_csv(plan.trajectory, out / "throw.csv")
write_joint_trajectory(plan_joint_message(plan, stride=10), out / "throw_joint_trajectory.yaml")
adapter.save(out / "adapter")
print(f"wrote {sorted(p.name for p in out.iterdir())}")
