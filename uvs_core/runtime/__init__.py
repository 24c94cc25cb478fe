"""Running a pipeline: connecting the stages, teaching the goal, probing, and the two schedules
(lockstep on a simulated clock, realtime threads on the wall clock) that move values between
stages. Stages never call each other."""
