#!/bin/sh
# Regenerates the quadrotor problem files of issue 3 with `tessera model quadrotor`.
# Run from the repository root: sh problems/generate_quadrotor.sh
# (TESSERA=path/to/tessera to use a built binary instead of `cargo run --release --`).
set -e
T=${TESSERA:-"cargo run --release -q -p tessera --"}
for m in 1 3 5; do
  $T model quadrotor --modes $m --ts 0.5 --inputs paper --scheduling paper -o problems/quadrotor_m${m}_paper_ts05.toml
  $T model quadrotor --modes $m --ts 0.5 --inputs paper --scheduling paper --wind worst-case -o problems/quadrotor_m${m}_paper_ts05_gust.toml
  $T model quadrotor --modes $m --ts 0.5 --inputs torques --scheduling yaw-rate -o problems/quadrotor_m${m}_torques_ts05.toml
done
$T model quadrotor --modes 1 --ts 0.1 --inputs paper --scheduling paper -o problems/quadrotor_m1_paper_ts01.toml
$T model quadrotor --modes 1 --ts 0.1 --inputs paper --scheduling paper --wind worst-case -o problems/quadrotor_m1_paper_ts01_gust.toml
$T model quadrotor --modes 3 --ts 0.5 --inputs torques --scheduling yaw-rate --wind measured -o problems/quadrotor_m3_torques_ts05_wind.toml
$T model quadrotor --modes 3 --ts 0.5 --inputs paper --scheduling paper --wind measured -o problems/quadrotor_m3_paper_ts05_wind.toml
$T model quadrotor --modes 5 --ts 0.5 --inputs paper --scheduling paper --wind measured -o problems/quadrotor_m5_paper_ts05_wind.toml
$T model quadrotor --modes 1 --ts 0.1 --inputs paper --scheduling paper --wind measured -o problems/quadrotor_m1_paper_ts01_wind.toml
$T model quadrotor --modes 1 --ts 0.5 --inputs paper --wind measured -o problems/quadrotor_m1_paper_ts05_wind.toml
