# yaml-language-server: $schema=../../schemas/suite.schema.json
#
# Starts with the last wrist joint near its limit, the goal past it the short way (written by
# benchmarks/near_limits_starts.py, which documents the distribution): q6 = -2 pi + U(0.05, 0.5)
# rad, joints 1-5 the goal's + U(-0.05, 0.05) rad. The goal's q6* - 2 pi is past the limit, 18-44
# deg of roll away the short way: the law turns the wrist into its limit. `fast` is
# examples/four_dots_fast.yaml as it is (a blocked run ends with exit 3); `unwind` turns the
# wrist by 2 pi away from its limit and goes on (task.limits.unwind, docs/limits.md).
#
#   uvs bench benchmarks/suites/near_limits.yaml --jobs 2
name: near_limits
pipeline: ../../examples/four_dots_fast.yaml
world: projected
set: [task.max_steps=3000]
trials: 1
baseline: fast
variants:
  - name: fast
    set: [task.limits.unwind=false]
  - name: unwind
    set: [task.limits.unwind=true]
scenarios:
  - {name: s00, set: ["task.start.joints=[-0.259184, -1.518536, 2.284163, -2.453694, -1.539469, -5.960199]"]}
  - {name: s01, set: ["task.start.joints=[-0.271698, -1.450469, 2.294482, -2.360482, -1.589613, -5.860719]"]}
  - {name: s02, set: ["task.start.joints=[-0.296719, -1.515666, 2.361489, -2.446155, -1.560786, -6.14863]"]}
  - {name: s03, set: ["task.start.joints=[-0.314315, -1.521834, 2.360193, -2.397131, -1.611383, -6.017612]"]}
  - {name: s04, set: ["task.start.joints=[-0.228574, -1.494382, 2.37769, -2.447263, -1.56006, -5.87233]"]}
  - {name: s05, set: ["task.start.joints=[-0.24238, -1.464721, 2.331599, -2.426767, -1.615403, -6.049372]"]}
  - {name: s06, set: ["task.start.joints=[-0.269064, -1.511188, 2.316973, -2.417897, -1.522052, -5.92974]"]}
  - {name: s07, set: ["task.start.joints=[-0.26037, -1.455794, 2.357635, -2.432826, -1.590779, -6.230816]"]}
  - {name: s08, set: ["task.start.joints=[-0.290183, -1.446787, 2.311937, -2.376492, -1.533806, -6.036138]"]}
  - {name: s09, set: ["task.start.joints=[-0.235855, -1.516833, 2.340381, -2.377594, -1.549189, -5.846008]"]}
  - {name: s10, set: ["task.start.joints=[-0.22728, -1.524747, 2.36291, -2.440419, -1.569516, -5.923119]"]}
  - {name: s11, set: ["task.start.joints=[-0.310023, -1.495587, 2.340216, -2.452478, -1.606003, -6.201496]"]}
  - {name: s12, set: ["task.start.joints=[-0.297798, -1.45084, 2.298998, -2.437418, -1.585807, -5.931485]"]}
  - {name: s13, set: ["task.start.joints=[-0.2364, -1.459985, 2.361168, -2.429202, -1.613076, -5.956979]"]}
  - {name: s14, set: ["task.start.joints=[-0.239782, -1.50942, 2.35034, -2.369335, -1.556664, -5.890144]"]}
  - {name: s15, set: ["task.start.joints=[-0.253606, -1.463933, 2.314507, -2.450863, -1.563636, -5.909738]"]}
  - {name: s16, set: ["task.start.joints=[-0.266188, -1.502441, 2.289473, -2.420539, -1.558645, -5.839601]"]}
  - {name: s17, set: ["task.start.joints=[-0.238373, -1.529418, 2.33584, -2.418539, -1.599302, -6.040511]"]}
  - {name: s18, set: ["task.start.joints=[-0.282949, -1.473774, 2.308148, -2.447075, -1.523819, -5.943241]"]}
  - {name: s19, set: ["task.start.joints=[-0.280842, -1.452928, 2.307453, -2.449342, -1.589742, -5.881751]"]}
