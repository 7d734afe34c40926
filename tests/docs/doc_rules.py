# The documented commands that tests/docs/doc_commands.py does not run as printed: why not, or
# what it changes to run them in a short time (tests/docs/README.md). Every other command of
# README.md and docs/*.md runs exactly as printed, from the repository root.
#
# Rule(FILE, COMMAND, ...): FILE is "README.md", "docs/NAME.md" or "*" (any page); COMMAND is the
# start of the command as the page prints it (continuation lines joined with "\\\n"); whole=True
# matches only the command that is exactly COMMAND. Then one or more of:
#   skip="REASON"        not run; listed with the reason (needs hardware, root, systemd, ...)
#   sub=((OLD, NEW),)    run with OLD replaced by NEW (short durations); the list shows both
#   interrupt=SECONDS    it runs until Ctrl-C: it gets one (SIGINT to its process group) then,
#                        and must exit 0
#   timeout=SECONDS      its time limit instead of 60 s
#   setup=("CMD &", ...) run before it in its block ("&": in the background, stopped with Ctrl-C
#                        at the end of the block), e.g. the server a page says is running
# A rule that matches no command fails the test (so a changed command is looked at again).
import collections

Rule = collections.namedtuple("Rule", "file command skip sub interrupt timeout setup whole",
                              defaults=("", (), 0, 0, (), False))

SERVER = "build/server/app/kudaku-server --log-level warn &"
SETTLE = "sleep 2"
MEASUREMENT = "a timed measurement at real-time priority beside cyclictest (run by hand under the machine's measurement lock)"
VIEWER_MEASUREMENT = "a timed measurement: 20 s of the largest scene at real-time priority beside kudaku-view (run by hand on an otherwise idle machine)"
RT_PIN = ("chrt -f 80 taskset -c 1 ", "")
RT_PIN2 = ("chrt -f 80 taskset -c 0,1 ", "")
QUICK_BENCH = ("build/bench/bench_scaling", "build/bench/bench_scaling --benchmark_min_time=0.01")

RULES = [
    # Fragments in the prose: a tool or an option named, not a command to run by itself.
    Rule("*", "cmake --install", whole=True, skip="a fragment (names the install step), not a command"),
    Rule("*", "systemctl stop", whole=True, skip="a fragment (names a systemd verb), not a command"),
    Rule("*", "systemctl start", whole=True, skip="a fragment (names a systemd verb), not a command"),
    Rule("*", "valgrind --tool=callgrind", whole=True, skip="a fragment (names the tool), not a command"),
    Rule("*", "flock /work/wt/measure.lock", whole=True, skip="a fragment (names the measurement lock), not a command"),
    Rule("*", "chrt -f 80 taskset -c 1", whole=True, skip="a fragment (names the real-time pinning), not a command"),
    Rule("*", "chrt -f 80 taskset -c 0,1", whole=True, skip="a fragment (names the real-time pinning), not a command"),
    Rule("*", "taskset -c 0,1", whole=True, skip="a fragment (names the pinning), not a command"),
    Rule("*", "flock /work/measure.lock", whole=True, skip="a fragment (names the measurement lock), not a command"),
    Rule("docs/checks.md", "chrt -i 0 nice -n 19", whole=True, skip="a fragment (names the idle priority the checks run at), not a command"),
    Rule("docs/scenes.md", "--set ", skip="an option of kudaku-sim / kudaku-server (examples to add to a command), not a command"),

    # The suite itself, and parts of it.
    Rule("*", "bash scripts/test.sh", skip="the test suite itself (CI runs it: .ci/run)"),
    Rule("*", "ctest ", skip="runs tests of this suite, which ctest runs anyway"),
    Rule("*", "build/tests/core/test_core", skip="a test program of this suite, which ctest runs anyway"),

    # README.md: the demo runs until Ctrl-C.
    Rule("README.md", "bash scripts/demo.sh    # (1)", interrupt=25),
    Rule("README.md", "bash scripts/demo.sh --secure", interrupt=30),
    Rule("README.md", "bash scripts/demo.sh --priority 80 --mlock", interrupt=20),
    Rule("README.md", "bash scripts/demo.sh --crown", interrupt=25),
    Rule("README.md", "bash scripts/check.sh", whole=True, skip="more than a minute (builds the asan and tsan trees, fuzzes and analyses the tree: docs/checks.md)"),
    # docs/checks.md: the checked builds and the analysers each take more than a minute.
    Rule("docs/checks.md", "scripts/analyse.sh tidy", skip="more than a minute (clang-tidy over the tree)"),
    Rule("docs/checks.md", "scripts/analyse.sh cppcheck", skip="more than a minute (cppcheck over the tree)"),
    Rule("docs/checks.md", "cmake --preset asan", skip="the asan tree's configure and build (more than a minute; scripts/check.sh asan runs them)"),
    Rule("docs/checks.md", "cmake --build build-asan", skip="the asan tree's build (more than a minute; scripts/check.sh asan runs it)"),
    Rule("docs/checks.md", "bash scripts/check.sh ci", skip="more than a minute (the asan build of the core and safety tests and the fuzz targets)"),
    Rule("README.md", "build/tools/kudaku-haptics study", skip="more than a minute (about 6 minutes: every figure of docs/haptics.md)"),

    # docs/deploy.md: installed packages, systemd, a lab network.
    Rule("docs/deploy.md", "cmake --install build --prefix /opt/kudaku", timeout=180),  # into the page's scratch /opt
    Rule("docs/deploy.md", "/opt/kudaku/bin/kudaku-server", interrupt=4),
    Rule("docs/deploy.md", "cpack --config build/CPackConfig.cmake", timeout=240),  # two .deb of the whole build
    Rule("docs/deploy.md", "cp -r /usr/share/kudaku/examples/driver_template", skip="needs the kudaku-dev Debian package installed (tests/install/test_package.cpp runs these steps on an installed package)"),
    Rule("docs/deploy.md", "cmake -S . -B build            # -DCMAKE_PREFIX_PATH", skip="the driver template's build, in my-driver/ of the line above (needs the installed kudaku-dev package)"),
    Rule("docs/deploy.md", "cmake --build build", whole=False, skip="the driver template's build, in my-driver/ (needs the installed kudaku-dev package)"),
    Rule("docs/deploy.md", "build/kudaku-driver-template --domain 0 --duration 5", skip="the driver template built in my-driver/ (needs the installed kudaku-dev package)"),
    Rule("docs/deploy.md", "kudaku-driver-template --domain 18 --duration 10", skip="the installed package's kudaku-driver-template (tests/install/test_package.cpp runs it)"),
    Rule("docs/deploy.md", "apt-get install ./build/packages/", skip="installs Debian packages into the system (tests/install/test_package.cpp installs them in a scratch root)"),
    Rule("docs/deploy.md", "systemctl ", skip="needs systemd as the service manager (tests/install checks the unit with systemd-analyze)"),
    Rule("docs/deploy.md", "journalctl ", skip="needs systemd's journal of a running service"),
    Rule("docs/deploy.md", "cyclictest -m -p 80 -a 3 -i 1000 -D 60", skip="the lab machine's check of its isolated CPU 3 (60 s at SCHED_FIFO 80); more than a minute"),
    Rule("docs/deploy.md", "scripts/latency_report.sh 30", skip=MEASUREMENT + "; more than a minute"),
    Rule("docs/deploy.md", "export KUDAKU_DDS_INTERFACE=enp3s0", skip="a lab network's interface and peers: nothing is sent beyond loopback from here"),
    Rule("docs/deploy.md", "export CYCLONEDDS_URI=", skip="a lab network's interface and peers: nothing is sent beyond loopback from here"),

    # docs/devices.md: a real device driver.
    Rule("docs/devices.md", "my_falcon_driver |", skip="needs a haptic device and its driver (my_falcon_driver stands for yours)"),
    Rule("docs/devices.md", "kudaku-tool --tool-id 1 poke", setup=(SERVER, SETTLE)),

    # docs/foxglove.md: beside a running session.
    Rule("docs/foxglove.md", "build/client_examples/recorder/kudaku-record -o session.mcap", interrupt=4, setup=(SERVER, SETTLE)),
    Rule("docs/foxglove.md", "kudaku-record -o session.mcap --scene-rate 10", interrupt=3, setup=(SERVER, SETTLE)),
    Rule("docs/foxglove.md", "kudaku-record -o session.mcap --no-scene", interrupt=3),
    Rule("docs/foxglove.md", "kudaku-record -o session.mcap --scene-bodies both", interrupt=3, setup=(SERVER, SETTLE)),
    Rule("docs/foxglove.md", "build/client_examples/bridge/kudaku-bridge", interrupt=3, setup=(SERVER, SETTLE)),
    Rule("docs/foxglove.md", "flock /work/wt/measure.lock ip netns exec", skip=MEASUREMENT + " (in its network namespace ns-i13); more than a minute"),

    # docs/haptics.md
    Rule("docs/haptics.md", "build/tools/kudaku-haptics study", skip="more than a minute (about 6 minutes)"),
    Rule("docs/haptics.md", "cyclictest -p 80", skip=MEASUREMENT),
    Rule("docs/haptics.md", "chrt -f 60 taskset -c 1 build/tools/kudaku-trace config/scenes/demo.yaml",
         sub=(("chrt -f 60 taskset -c 1 ", ""), ("--runs 3", "--runs 1"))),
    Rule("docs/haptics.md", "chrt -f 60 build/bench/bench_scaling --benchmark_filter='BM_Press'",
         sub=(("chrt -f 60 ", ""), ("'BM_Press'", "'BM_Press/block:0/'"))),
    Rule("docs/haptics.md", "build/server/app/kudaku-server --scene config/scenes/demo.yaml --priority 80", skip=MEASUREMENT),

    # docs/latency.md
    Rule("docs/latency.md", "build/client_examples/latency/kudaku-latency --mode free   --duration 30", sub=(("--duration 30", "--duration 3"),)),
    Rule("docs/latency.md", "build/client_examples/latency/kudaku-latency --mode locked --duration 30", sub=(("--duration 30", "--duration 3"),)),
    Rule("docs/latency.md", "sudo build/client_examples/latency/kudaku-latency", skip=MEASUREMENT.replace("beside cyclictest ", "") + "; needs sudo"),
    Rule("docs/latency.md", "cyclictest -p 80", skip=MEASUREMENT),
    Rule("docs/latency.md", "build/server/app/kudaku-server --priority 80 --cpu 1", skip=MEASUREMENT),
    Rule("docs/latency.md", "build/client_examples/latency/kudaku-latency --domain 44 --mode locked --priority 70", skip=MEASUREMENT),

    # docs/model.md
    Rule("docs/model.md", "scripts/accuracy.py --counts 0,3,4,8 --refs 16,32,64,128 --json", skip="more than a minute (about 20 minutes on two cores)"),
    Rule("docs/model.md", "scripts/accuracy.py --counts 0,3,4,8 --refs 16,32,64,128 --from-json", skip="reads acc.json of the line above (not run: about 20 minutes)"),

    # docs/performance.md: timed measurements, run here without their real-time pinning and
    # with short runs; the long ones are not run.
    Rule("docs/performance.md", "chrt -f 80 taskset -c 1 build/server/app/kudaku-sim", sub=(RT_PIN,)),
    Rule("docs/performance.md", "chrt -f 80 taskset -c 1 build/tools/kudaku-trace config/scenes/pattern_d.yaml --runs 7", sub=(RT_PIN, ("--runs 7", "--runs 1"))),
    Rule("docs/performance.md", "chrt -f 80 taskset -c 1 build/tools/kudaku-trace config/scenes/pattern_d.yaml --runs 5", sub=(RT_PIN, ("--runs 5", "--runs 1"))),
    Rule("docs/performance.md", "chrt -f 80 taskset -c 0,1 build/bench/bench_scaling --benchmark_filter='BM_Crack/size:5/", sub=(RT_PIN2, QUICK_BENCH)),
    Rule("docs/performance.md", "KUDAKU_BENCH_BUILD_SUBSTEPS=1 KUDAKU_BENCH_SKIN=0.5 chrt", sub=(RT_PIN2, QUICK_BENCH)),
    Rule("docs/performance.md", "chrt -f 80 taskset -c 1 build/bench/bench_scaling --benchmark_filter='BM_Crack/size:[0-6]/threads:1/'", sub=(RT_PIN, QUICK_BENCH)),
    Rule("docs/performance.md", "chrt -f 80 taskset -c 0,1 build/bench/bench_scaling --benchmark_filter='BM_Crack/size:[0-6]/threads:1/'", sub=(RT_PIN2, QUICK_BENCH)),
    Rule("docs/performance.md", "chrt -f 80 taskset -c 1 build/bench/bullet/bench_bullet", sub=(RT_PIN, ("--benchmark_repetitions=3", "--benchmark_repetitions=1 --benchmark_min_time=0.01"))),
    Rule("docs/performance.md", "build/bench/bullet/bench_bullet --benchmark_repetitions=3", skip="more than a minute (every body size against Bullet's three solvers, the largest several seconds a run)"),
    Rule("docs/performance.md", "chrt -f 80 taskset -c 0,1 build/bench/bench_scaling     # both tables", skip="more than a minute (every lattice size on one and two threads)"),
    Rule("docs/performance.md", "KUDAKU_BENCH_SKIN=1.0 build/bench/bench_scaling", skip="more than a minute (every lattice size on one and two threads)"),
    Rule("docs/performance.md", "chrt -f 80 taskset -c 1 build/bench/bench_step", sub=(RT_PIN, ("build/bench/bench_step", "build/bench/bench_step --benchmark_min_time=0.01"))),
    Rule("docs/performance.md", "build/bench/bench_step                 # Google", sub=(("build/bench/bench_step", "build/bench/bench_step --benchmark_min_time=0.01"),)),
    Rule("docs/performance.md", "valgrind --tool=callgrind ", sub=((" -q", " -q --duration 0.05"),)),
    Rule("docs/performance.md", "build/tools/kudaku-trace config/scenes/pattern_a.yaml --runs 5", sub=(("--runs 5", "--runs 1"),)),
    Rule("docs/performance.md", "build/tools/kudaku-trace config/scenes/pattern_d.yaml --runs 5 --csv", sub=(("--runs 5", "--runs 1"),)),
    Rule("docs/performance.md", "build/tools/kudaku-trace config/scenes/pattern_d.yaml --runs 5      #", sub=(("--runs 5", "--runs 1"),)),
    Rule("docs/performance.md", "apt-get install -y libbullet-dev", skip="changes the system's packages (scripts/setup.sh installs scripts/packages.txt)"),
    Rule("docs/performance.md", "cmake -S . -B build -G Ninja", timeout=180),
    Rule("docs/performance.md", "sudo scripts/latency_report.sh 30", skip=MEASUREMENT + "; more than a minute"),

    # docs/recording.md: beside a running server, short recordings.
    Rule("docs/recording.md", "build/client_examples/recorder/kudaku-record --domain 0", interrupt=3,
         setup=("build/server/app/kudaku-server --log-level warn --state-every 1 &", SETTLE)),
    Rule("docs/recording.md", "kudaku-record --duration 60 -o one-minute.mcap", sub=(("--duration 60", "--duration 2"),)),
    Rule("docs/recording.md", "kudaku-record --topics 'Tool*'", interrupt=3),
    Rule("docs/recording.md", "kudaku-record --split-size 1G", interrupt=3),
    Rule("docs/recording.md", "kudaku-record --compression lz4", interrupt=3),
    Rule("docs/recording.md", "kudaku-record --recover killed.mcap fixed.mcap",
         setup=("build/client_examples/recorder/kudaku-record -q -o killed.mcap & sleep 3; kill -9 $! ; wait $! || true",)),
    # 15 s: the page's replay starts 12.5 s in (--from 12.5), so the session must be longer.
    Rule("docs/recording.md", "kudaku-record --reset -o session.mcap", interrupt=15,
         setup=("build/server/app/kudaku-server --log-level warn --state-every 1 --set snapshot_every=2 &", SETTLE,
                "build/client_examples/tool/kudaku-tool -q --tool-id 1 --wait-server 20 poke --repeat 100 &")),
    # A split recording of 0.5 s parts (16 in 8 s; a quiet body compresses to a few hundred KiB
    # a second, so size parts would be few) with WorldSnapshots in each (every 0.1 s: the two
    # parts alone verify from theirs), of its own server on domain 1: the session
    # server above still runs on domain 0 until the end of the block, and a recorder beside both
    # would interleave two servers' ticks (parts 3 and 4 then failed to verify on a loaded
    # machine).
    Rule("docs/recording.md", "kudaku-sim --verify split.mcap", setup=(
        "build/server/app/kudaku-server --domain 1 --log-level warn --state-every 1 --set snapshot_every=0.1 &", SETTLE,
        "build/client_examples/recorder/kudaku-record --domain 1 -q --split-duration 0.5 --duration 8 -o split.mcap",)),
    Rule("docs/recording.md", "kudaku-sim --from-snapshot session.mcap --from-tick 20000", sub=(("--from-tick 20000", "--from-tick 2000"),)),
    Rule("docs/recording.md", "scripts/long_session.sh 2", skip="more than a minute (two minutes; ctest's LongSession.TwoMinutes runs it)"),
    Rule("docs/recording.md", "kudaku-replay session.mcap --topics 'Sim*' --topics BodyState --loop", interrupt=3),
    Rule("docs/recording.md", "kudaku-replay session.mcap --wait-readers 30", setup=(
        "build/client_examples/recorder/kudaku-record -q -o replayed.mcap &",)),
    Rule("docs/recording.md", "scripts/long_session.sh 60", skip="more than a minute (one hour)"),
    Rule("docs/recording.md", "RT=1 scripts/long_session.sh 60", skip="more than a minute (one hour)"),
    Rule("docs/recording.md", "RECORD_ARGS=\"--split-size 1G\" scripts/long_session.sh 60", skip="more than a minute (one hour)"),

    # docs/reproduction.md
    Rule("docs/reproduction.md", "cmake --build build && scripts/reproduce.sh", skip="more than a minute (about a minute on two cores alone; tests/reproduction checks the patterns)"),

    # docs/safety.md
    Rule("docs/safety.md", "bash scripts/soak.sh 30 --rt", skip="more than a minute (30 minutes; ctest's Soak.SixtySecondsOfTheDemoWithBodyStateEveryTick runs 60 s of it)"),
    Rule("docs/safety.md", "flock /work/wt/measure.lock bash scripts/security/benchmark.sh 20", skip=MEASUREMENT + "; more than a minute"),

    # docs/server.md: the server runs until Ctrl-C.
    Rule("docs/server.md", "cmake -S . -B build -G Ninja && cmake --build build", timeout=180),
    Rule("docs/server.md", "build/server/app/kudaku-server ", interrupt=3),

    # docs/viewer.md
    Rule("docs/viewer.md", "build/server/app/kudaku-server --dds-config config/cyclonedds.xml", interrupt=3),
    Rule("docs/viewer.md", "build/client_examples/viewer/kudaku-view --dds-config config/cyclonedds.xml", whole=True,
         skip="needs a display (a desktop session); the Xvfb block below runs it headless"),
    Rule("docs/viewer.md", "Xvfb :99", setup=(SERVER, SETTLE)),
    # docs/viewer.md, "Measured": the frame-time measurement, block by block as printed.
    Rule("docs/viewer.md", "Xvfb :186 ", skip=VIEWER_MEASUREMENT),
    Rule("docs/viewer.md", "build/server/app/kudaku-server -c config/server.yaml --scene config/scenes/mug.yaml --ticks 20000", skip=VIEWER_MEASUREMENT),
    Rule("docs/viewer.md", "DISPLAY=:186 build/client_examples/viewer/kudaku-view --draw solid", skip=VIEWER_MEASUREMENT),
    Rule("docs/viewer.md", "wait %2", skip=VIEWER_MEASUREMENT),
    Rule("docs/viewer.md", "build/client_examples/snapshot/kudaku-snapshot --out shots", setup=(SERVER, SETTLE)),
]
