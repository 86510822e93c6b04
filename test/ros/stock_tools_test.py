#!/usr/bin/python3
"""swimmer_sim, snake_policy and snake_deploy driven only through ROS's stock command-line tools.

Started by test/ros/stock_tools.test (a lockstep sim in /swimmer, the policy's; a realtime sim in /swimmer_rt;
snake_policy with ~env ros, idle). Every call is a `rostopic` / `rosservice` / `rosbag` subprocess (plus
`rosnode info` to see that the bag recorder is connected before a run starts) in the command forms
docs/ROS_API.md and README.md print, each with a timeout; their YAML output is parsed and checked.

Every call goes through Tool / check_result, which turns a tool that cannot load a message or service type
(a missing Python message package: "Cannot load message class for [...]", "Unable to load type [...]",
ImportError, ...) into a failure that names the tool, the type and the Debian package to install.

    rostest snake_rl stock_tools.test
"""

import csv
import math
import os
import re
import shutil
import signal
import subprocess
import sys
import tempfile
import threading
import time
import unittest

import yaml

PKG = 'snake_rl'
NAME = 'stock_tools'

TOOL_TIMEOUT = 30.0  # s, any single tool call (one takes 1 to 3 s on a loaded 2-core VM, most of it python start-up)
RUN_ROOT = '/tmp/snake_rl_stock_tools_test'  # snake_policy's ~run_dir in stock_tools.test

SIM = '/swimmer/swimmer_sim'  # lockstep, 100-step episodes, the policy's ~sim_ns
RT_NS = '/swimmer_rt'
RT_SIM = RT_NS + '/swimmer_sim'  # realtime
GROUND_NS = '/swimmer_ground'
GROUND_SIM = GROUND_NS + '/swimmer_sim'  # realtime, medium ground, position servos
POLICY = '/snake_policy'

# The runs' env_options must match the lockstep sim (max_episode_steps 100), else ~start names the difference.
RUN_CONFIG = "config: 'env_options: {max_episode_steps: 100}'"
SMALL_RUN = '{algorithm: ppo, %s, total_steps: 3000, seed: 1}' % RUN_CONFIG  # ~1-2 s of PPO through the sim
# A run still training between any two calls, until the test stops it (~10 s of PPO at 6000 steps/s).
LONG_RUN = '{algorithm: ppo, %s, total_steps: 60000, seed: 2}' % RUN_CONFIG

# docs/ROS_API.md's services (their types for reference: the `rosservice call`s below exercise them) and topics;
# roscpp adds get_loggers / set_logger_level to every node.
SIM_SERVICES = {
    'step': 'snake_rl/Step',
    'reset': 'snake_rl/Reset',
    'get_info': 'snake_rl/GetInfo',
    'set_fluid': 'snake_rl/SetFluid',
    'set_paused': 'std_srvs/SetBool',
    'save_state': 'snake_rl/SaveState',
    'load_state': 'snake_rl/LoadState',
}
POLICY_SERVICES = {
    'start': 'snake_rl/StartTraining',
    'pause': 'std_srvs/Trigger',
    'resume': 'std_srvs/Trigger',
    'stop': 'std_srvs/Trigger',
    'save_checkpoint': 'snake_rl/SaveCheckpoint',
    'load_checkpoint': 'snake_rl/LoadCheckpoint',
    'evaluate': 'snake_rl/Evaluate',
    'get_status': 'snake_rl/GetStatus',
}
ROSCPP_SERVICES = {'get_loggers', 'set_logger_level'}
SIM_TOPICS = {
    'joint_states': 'sensor_msgs/JointState',
    'odom': 'nav_msgs/Odometry',
    'step_info': 'snake_rl/StepInfo',
    'joint_commands': 'std_msgs/Float64MultiArray',
    'step_command': 'snake_rl/StepCommand',
}
OTHER_TOPICS = {
    '/tf': 'tf2_msgs/TFMessage',
    POLICY + '/status': 'snake_rl/TrainingStatus',
    POLICY + '/episode': 'snake_rl/EpisodeStats',
}


# ---------------------------------------------------------------------------------------------------------
# Running the tools


class ToolFailure(AssertionError):
    """A tool call that failed, timed out or answered something unusable (a test failure, not an error)."""


class MissingPythonType(ToolFailure):
    """A tool could not load a message or service type: its Python package is missing."""


# What rostopic, rosservice, rosmsg and genpy print when a type's Python module cannot be loaded, with the
# kind of module (msg / srv) the type lives in.
_TYPE_LOAD_FAILURES = [
    (re.compile(r'Cannot load message class for \[([^\]]+)\]'), 'msg'),  # rostopic echo / hz / info
    (re.compile(r'Unable to load type \[([^\]]+)\]'), 'srv'),  # rosservice call
    (re.compile(r'Unable to load msg \[([^\]]+)\]'), 'msg'),  # rosmsg, nested types
    (re.compile(r'invalid message type: ([\w/]+)'), 'msg'),  # rostopic pub
    (re.compile(r'Cannot load service class for \[([^\]]+)\]'), 'srv'),
]
_NO_MODULE = re.compile(r"(?:ModuleNotFoundError|ImportError): No module named '([\w.]+)'")


def _python_package(module_root):
    """Where the Python module `module_root` comes from, for the failure message."""
    if module_root == PKG:
        return ("%s's generated messages in the devel space, lib/python3/dist-packages/%s: build the package "
                "and source devel/setup.bash" % (PKG, PKG))
    return 'python3-' + module_root.replace('_', '-')


def _import_error(module, env):
    """Why `import module` fails with the tools' interpreter and environment (None: it imports)."""
    python = '/usr/bin/python3' if os.path.exists('/usr/bin/python3') else sys.executable
    try:
        p = subprocess.run([python, '-c', 'import importlib, sys; importlib.import_module(sys.argv[1])', module],
                           stdout=subprocess.PIPE, stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL,
                           env=env, timeout=20, universal_newlines=True)
    except subprocess.TimeoutExpired:
        return 'import %s did not finish within 20 s' % module
    if p.returncode == 0:
        return None
    lines = [l for l in p.stdout.strip().splitlines() if l.strip()]
    return lines[-1] if lines else 'exit code %d' % p.returncode


def missing_python_type(tool, output, env=None):
    """The diagnosis if `tool`'s output says it could not load a message/service type (or import a module),
    else None. E.g. "rostopic cannot load sensor_msgs/JointState: its Python package (python3-sensor-msgs)
    is missing". The type's own package is imported to tell a missing package from a missing dependency
    (tf2_msgs needs geometry_msgs) or a type that does not exist."""
    for pattern, kind in _TYPE_LOAD_FAILURES:
        m = pattern.search(output)
        if not m:
            continue
        type_name = m.group(1)
        pkg = type_name.split('/')[0]
        module = '%s.%s' % (pkg, kind)
        error = _import_error(module, env)
        missing = _NO_MODULE.search(error or '')
        if missing:
            root = missing.group(1).split('.')[0]
            if root == pkg:
                return '%s cannot load %s: its Python package (%s) is missing' % (tool, type_name,
                                                                                  _python_package(root))
            return ('%s cannot load %s: it needs the Python module %s, whose package (%s) is missing' %
                    (tool, type_name, root, _python_package(root)))
        if error:
            return '%s cannot load %s: importing %s fails: %s' % (tool, type_name, module, error)
        return ('%s cannot load %s: %s imports, but has no such type (is %s built, is its Python package %s '
                'up to date?)' % (tool, type_name, module, pkg, _python_package(pkg)))
    m = _NO_MODULE.search(output)
    if m:
        root = m.group(1).split('.')[0]
        return '%s cannot import %s: its Python package (%s) is missing' % (tool, m.group(1), _python_package(root))
    return None


class ToolResult(object):
    def __init__(self, args, returncode, stdout, stderr, timed_out, elapsed):
        self.args = args
        self.tool = os.path.basename(args[0])
        self.returncode = returncode
        self.stdout = stdout
        self.stderr = stderr
        self.timed_out = timed_out
        self.elapsed = elapsed

    def command(self):
        return ' '.join(a if re.match(r'^[\w/.:=@%+-]+$', a) else "'%s'" % a for a in self.args)

    def describe(self, limit=3000):
        text = 'command: %s\nexit code: %s (%.1f s)\nstdout:\n%s\nstderr:\n%s' % (
            self.command(), self.returncode, self.elapsed, self.stdout[-limit:], self.stderr[-limit:])
        return text


class Tool(object):
    """One tool process in its own session; reader threads collect its output, so it never blocks on a full
    pipe, and every way of ending it is bounded (SIGINT, then SIGTERM, then SIGKILL of its process group)."""

    started = 0  # tool processes started by this test, for the summary on stderr

    def __init__(self, args, env=None):
        self.args = [str(a) for a in args]
        self.env = dict(os.environ)
        self.env['PYTHONUNBUFFERED'] = '1'  # rostopic hz / echo output arrives as it is printed
        if env:
            self.env.update(env)
        self.start_time = time.time()
        Tool.started += 1
        self._out = []
        self._err = []
        self._lock = threading.Lock()
        self.timed_out = False
        self.proc = subprocess.Popen(self.args, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                                     stdin=subprocess.DEVNULL, env=self.env, start_new_session=True)
        self._readers = [threading.Thread(target=self._read, args=(self.proc.stdout, self._out)),
                         threading.Thread(target=self._read, args=(self.proc.stderr, self._err))]
        for t in self._readers:
            t.daemon = True
            t.start()

    def _read(self, pipe, sink):
        for line in iter(pipe.readline, b''):
            with self._lock:
                sink.append(line.decode('utf-8', 'replace'))
        pipe.close()

    def stdout(self):
        with self._lock:
            return ''.join(self._out)

    def stderr(self):
        with self._lock:
            return ''.join(self._err)

    def running(self):
        return self.proc.poll() is None

    def wait_for(self, predicate, timeout):
        """Waits until predicate(stdout) holds or the process ends; True if it held."""
        deadline = time.time() + timeout
        while time.time() < deadline:
            if predicate(self.stdout()):
                return True
            if not self.running():
                return predicate(self.stdout())
            time.sleep(0.05)
        return predicate(self.stdout())

    def _signal_group(self, sig):
        try:
            os.killpg(self.proc.pid, sig)
        except (ProcessLookupError, PermissionError):
            pass

    def _wait(self, timeout):
        try:
            self.proc.wait(timeout=timeout)
            return True
        except subprocess.TimeoutExpired:
            return False

    def _end(self):
        """Ends whatever is left of the process group, escalating."""
        for sig, grace in ((signal.SIGINT, 10.0), (signal.SIGTERM, 5.0), (signal.SIGKILL, 5.0)):
            if not self.running():
                break
            self._signal_group(sig)
            self._wait(grace)

    def interrupt(self, timeout=20.0):
        """SIGINT to the tool itself (what Ctrl-C would do: rosbag record forwards it to its recorder), then
        waits for it to exit; escalates if it does not."""
        if self.running():
            try:
                self.proc.send_signal(signal.SIGINT)
            except ProcessLookupError:
                pass
            if not self._wait(timeout):
                self.timed_out = True
                self._end()
        return self.result()

    def finish(self, timeout=TOOL_TIMEOUT):
        """Waits for the tool to exit by itself within `timeout`; kills it (timed_out) if it does not."""
        if not self._wait(max(0.0, self.start_time + timeout - time.time())):
            self.timed_out = True
            self._end()
        return self.result()

    def result(self):
        if self.running():
            self._end()
        self.proc.wait()
        for t in self._readers:
            t.join(5.0)
        return ToolResult(self.args, self.proc.returncode, self.stdout(), self.stderr(), self.timed_out,
                          time.time() - self.start_time)


def check_result(result, env=None, ok_codes=(0,)):
    """The one check every tool call goes through: a missing Python type fails the test naming the tool and
    the type; so do a timeout and an unexpected exit code."""
    diagnosis = missing_python_type(result.tool, result.stdout + '\n' + result.stderr, env)
    if diagnosis:
        raise MissingPythonType('%s\n%s' % (diagnosis, result.describe()))
    if result.timed_out:
        raise ToolFailure('%s did not finish in time\n%s' % (result.tool, result.describe()))
    if ok_codes is not None and result.returncode not in ok_codes:
        raise ToolFailure('%s failed\n%s' % (result.tool, result.describe()))
    return result


def run(args, timeout=TOOL_TIMEOUT, env=None, ok_codes=(0,)):
    """Runs one tool to completion (bounded by `timeout`) and checks it."""
    tool = Tool(args, env=env)
    return check_result(tool.finish(timeout), tool.env, ok_codes)


def run_all(commands, workers=4, check=True):
    """Independent tool calls, at most `workers` at a time (each python start-up costs ~0.5 s of CPU; in
    parallel the 2 cores share it); each is bounded like run() and, with `check`, checked. `commands`: lists
    of args, or (args, env) pairs. Results in order."""
    results = [None] * len(commands)
    pending = list(enumerate(commands))
    running = []
    try:
        while pending or running:
            while pending and len(running) < workers:
                i, command = pending.pop(0)
                args, env = command if isinstance(command, tuple) else (command, None)
                running.append((i, Tool(args, env=env)))
            i, tool = running.pop(0)
            results[i] = (tool.finish(TOOL_TIMEOUT), tool.env)
    finally:
        for _, tool in running:
            tool.result()  # ends it
    if check:
        return [check_result(r, env) for r, env in results]
    return results


def parse_yaml(result):
    """The first YAML document a tool printed (rosservice call's response, rostopic echo's message)."""
    try:
        docs = [d for d in yaml.safe_load_all(result.stdout) if d is not None]
    except yaml.YAMLError as e:
        raise ToolFailure('%s printed no valid YAML: %s\n%s' % (result.tool, e, result.describe()))
    if not docs or not isinstance(docs[0], dict):
        raise ToolFailure('%s printed no message\n%s' % (result.tool, result.describe()))
    return docs[0]


def call(service, request='{}', timeout=TOOL_TIMEOUT):
    """`rosservice call SERVICE "REQUEST"` -> the response as a dict."""
    return parse_yaml(run(['rosservice', 'call', service, request], timeout=timeout))


def call_all(requests):
    """Independent `rosservice call`s in parallel: [(service, request), ...] -> the responses."""
    return [parse_yaml(r) for r in run_all([['rosservice', 'call', s, q] for s, q in requests])]


def echo(topic, *options, timeout=TOOL_TIMEOUT):
    """`rostopic echo -n1 [OPTIONS] TOPIC` -> the message as a dict."""
    return parse_yaml(run(['rostopic', 'echo', '-n1'] + list(options) + [topic], timeout=timeout))


def stamp(header):
    return int(header['stamp']['secs']) + int(header['stamp']['nsecs']) * 1e-9


def floats(values):
    # PyYAML reads repr(1e-05) ("1e-05", no dot) and "nan" as strings: convert explicitly.
    return [float(v) for v in values]


# ---------------------------------------------------------------------------------------------------------


class StockToolsTest(unittest.TestCase):

    @classmethod
    def setUpClass(cls):
        # Bounded polling with rosservice until both sims and the policy node are up.
        wanted = ['%s/%s' % (SIM, s) for s in SIM_SERVICES] + ['%s/%s' % (RT_SIM, s) for s in SIM_SERVICES] + \
                 ['%s/%s' % (POLICY, s) for s in POLICY_SERVICES]
        deadline = time.time() + 90.0
        listed = set()
        while time.time() < deadline:
            listed = set(run(['rosservice', 'list']).stdout.split())
            if all(s in listed for s in wanted):
                break
            time.sleep(0.5)
        missing = [s for s in wanted if s not in listed]
        if missing:
            raise ToolFailure('services not up within 90 s: %s' % missing)

    @classmethod
    def tearDownClass(cls):
        sys.stderr.write('\nstock_tools_test: %d tool processes\n' % Tool.started)

    # ---- helpers ----

    def policy_status(self):
        return call(POLICY + '/get_status')['status']

    def leave_policy_idle(self):
        """The policy tests' cleanup: stop whatever run a failed test left behind (a passing one ends idle)."""
        if getattr(self, 'policy_idle', False):
            return
        if self.policy_status()['state'] != 'idle':
            call(POLICY + '/stop')

    def wait_for_state(self, states, timeout):
        deadline = time.time() + timeout
        status = self.policy_status()
        while status['state'] not in states and time.time() < deadline:
            time.sleep(0.2)
            status = self.policy_status()
        self.assertIn(status['state'], states, 'snake_policy did not reach %s within %.0f s: %s' %
                      (states, timeout, status))
        return status

    def load_checkpoint_documented(self, path, state, expected_state, expected_step):
        """~load_checkpoint as docs/ROS_API.md allows it in `state`: success, and the documented state and step."""
        load = call(POLICY + '/load_checkpoint', '{path: %s}' % path)
        self.assertOk(load, '~load_checkpoint while %s' % state)
        status = self.policy_status()
        self.assertEqual((status['state'], int(status['step'])), (expected_state, expected_step))
        return True

    def assertRefused(self, response, reason=None, what=''):
        self.assertIs(response['success'], False, '%s should be refused: %s' % (what, response))
        self.assertTrue(response['message'], '%s refused without a reason: %s' % (what, response))
        if reason:
            self.assertIn(reason, response['message'], what)

    def assertOk(self, response, what=''):
        self.assertIs(response['success'], True, '%s failed: %s' % (what, response))

    # ---- the helper itself ----

    def test_00_missing_python_type_is_named(self):
        """The detection every call goes through: a fake type, and real types whose Python package is hidden
        (a shadowing package on PYTHONPATH that fails to import, as if it were not installed)."""
        shadow = tempfile.mkdtemp(prefix='stock_tools_shadow_')
        try:
            for module in ('sensor_msgs', 'std_srvs', 'geometry_msgs'):
                os.makedirs(os.path.join(shadow, module, module))
                with open(os.path.join(shadow, module, module, '__init__.py'), 'w') as f:
                    f.write("raise ImportError(\"No module named '%s'\")\n" % module)

            def hide(module):
                return {'PYTHONPATH': os.path.join(shadow, module) + os.pathsep + os.environ.get('PYTHONPATH', '')}

            cases = [
                (['rostopic', 'pub', '-1', '/stock_tools_test/fake', 'no_such_pkg/Missing', '{}'], None,
                 'rostopic cannot load no_such_pkg/Missing: its Python package (python3-no-such-pkg) is missing'),
                (['rostopic', 'echo', '-n1', RT_NS + '/joint_states'], hide('sensor_msgs'),
                 'rostopic cannot load sensor_msgs/JointState: its Python package (python3-sensor-msgs) is missing'),
                (['rosservice', 'call', POLICY + '/pause', '{}'], hide('std_srvs'),
                 'rosservice cannot load std_srvs/Trigger: its Python package (python3-std-srvs) is missing'),
                (['rostopic', 'echo', '-n1', '/tf'], hide('geometry_msgs'),
                 'rostopic cannot load tf2_msgs/TFMessage: it needs the Python module geometry_msgs, whose '
                 'package (python3-geometry-msgs) is missing'),
            ]
            results = run_all([(args, env) for args, env, _ in cases], check=False)
            for (args, _, expected), (result, env) in zip(cases, results):
                with self.assertRaises(MissingPythonType, msg=result.describe()) as ctx:
                    check_result(result, env)
                self.assertIn(expected, str(ctx.exception))
        finally:
            shutil.rmtree(shadow, ignore_errors=True)

    # ---- the graph ----

    def test_01_services_and_topics_as_documented(self):
        """`rosservice list` / `rostopic list -v`: every documented service (and no undocumented one), every
        documented topic with its type."""
        listing, topic_listing = run_all([['rosservice', 'list'], ['rostopic', 'list', '-v']])
        listed = set(listing.stdout.split())
        for node, services in ((SIM, SIM_SERVICES), (RT_SIM, SIM_SERVICES), (POLICY, POLICY_SERVICES)):
            own = {s[len(node) + 1:] for s in listed if s.startswith(node + '/')}
            self.assertEqual(own - ROSCPP_SERVICES, set(services), '%s: services differ from docs/ROS_API.md' % node)
        # (the services' types are not asked one by one with `rosservice type`, 15 more python start-ups: every
        # `rosservice call` below loads the type the service advertises and fills / prints its fields)

        # rostopic list -v: " * /topic [type] N publisher(s)" under "Published topics:" / "Subscribed topics:"
        published = dict(re.findall(r'^\s*\* (\S+) \[(\S+)\] \d+ publishers?', topic_listing.stdout.split(
            'Subscribed topics:')[0], re.M))
        topics = dict(('%s/%s' % (ns, t), ty) for ns in ('/swimmer', RT_NS) for t, ty in SIM_TOPICS.items()
                      if t not in ('joint_commands', 'step_command'))
        topics.update(OTHER_TOPICS)
        for topic, msg_type in sorted(topics.items()):
            self.assertEqual(published.get(topic), msg_type, 'published %s\n%s' % (topic, topic_listing.stdout))
        subscribed = dict(re.findall(r'^\s*\* (\S+) \[(\S+)\] \d+ subscribers?', topic_listing.stdout.split(
            'Subscribed topics:')[-1], re.M))
        for ns in ('/swimmer', RT_NS):
            for t in ('joint_commands', 'step_command'):
                self.assertEqual(subscribed.get('%s/%s' % (ns, t)), SIM_TOPICS[t], '%s/%s' % (ns, t))

    # ---- the realtime sim ----

    def test_10_realtime_topics(self):
        """rostopic echo -n1 joint_states / odom / tf of the realtime sim, and rostopic hz of joint_states."""
        info = call(RT_SIM + '/get_info')
        self.assertEqual(info['mode'], 'realtime')
        joint_names = info['joint_names']
        self.assertEqual(joint_names, ['joint_1', 'joint_2'])
        head = info['head_frame']
        self.assertTrue(head.startswith('swimmer_rt/'), head)  # ~frame_prefix

        # rostopic hz: 25 Hz of wall time; wide bounds for a loaded 2-core VM. Four reports, then Ctrl-C.
        hz = Tool(['rostopic', 'hz', '-w', '50', RT_NS + '/joint_states'])
        try:
            # /tf carries the sim's world -> head and robot_state_publisher's links: each picked with --filter.
            # robot_state_publisher's base_link -> head is on /tf_static (latched).
            js, odom, tf, links, static = [parse_yaml(r) for r in run_all([
                ['rostopic', 'echo', '-n1', RT_NS + '/joint_states'],
                ['rostopic', 'echo', '-n1', RT_NS + '/odom'],
                ['rostopic', 'echo', '-n1', '--filter', "any(t.child_frame_id == '%s' for t in m.transforms)" % head,
                 '/tf'],
                ['rostopic', 'echo', '-n1', '--filter',
                 "any(t.child_frame_id == 'swimmer_rt/link_2' for t in m.transforms)", '/tf'],
                ['rostopic', 'echo', '-n1', '--filter',
                 "any(t.child_frame_id == 'swimmer_rt/head' for t in m.transforms)", '/tf_static'],
            ], workers=3)]
            reported = hz.wait_for(lambda out: out.count('average rate:') >= 4, TOOL_TIMEOUT)
        finally:
            result = check_result(hz.interrupt(), hz.env, ok_codes=None)
        rates = [float(r) for r in re.findall(r'average rate: ([0-9.]+)', result.stdout)]
        self.assertTrue(reported and rates, 'rostopic hz reported no rate\n' + result.describe())
        self.assertTrue(10.0 <= rates[-1] <= 40.0, 'joint_states at %.1f Hz, expected about 25\n%s' %
                        (rates[-1], result.describe()))

        self.assertEqual(js['name'], joint_names)
        for field in ('position', 'velocity', 'effort'):
            self.assertEqual(len(js[field]), len(joint_names), field)
            self.assertTrue(all(math.isfinite(v) for v in floats(js[field])), js)
        self.assertGreater(stamp(js['header']), 0.0)

        self.assertEqual(odom['header']['frame_id'], info['world_frame'])
        self.assertEqual(odom['child_frame_id'], head)
        self.assertEqual(float(odom['pose']['pose']['position']['z']), 0.0)
        q = odom['pose']['pose']['orientation']
        self.assertEqual((float(q['x']), float(q['y'])), (0.0, 0.0))  # a rotation about z
        self.assertAlmostEqual(float(q['z']) ** 2 + float(q['w']) ** 2, 1.0, places=9)
        self.assertGreater(stamp(odom['header']), 0.0)

        t = [t for t in tf['transforms'] if t['child_frame_id'] == head][0]
        self.assertEqual(t['header']['frame_id'], info['world_frame'])
        self.assertGreater(stamp(t['header']), 0.0)
        self.assertEqual(float(t['transform']['translation']['z']), 0.0)
        self.assertIn('swimmer_rt/link_3', [t['child_frame_id'] for t in links['transforms']])
        fixed = [t for t in static['transforms'] if t['child_frame_id'] == 'swimmer_rt/head'][0]
        self.assertEqual(fixed['header']['frame_id'], head)  # the root, base_link, at the head frame's origin

    def test_11_realtime_services(self):
        """~step refused in realtime; ~set_paused stops the clock; ~reset, ~save_state work in realtime."""
        step, pause = call_all([(RT_SIM + '/step', '{command: [0.5, -0.5], steps: 1}'),
                                (RT_SIM + '/set_paused', '{data: true}')])
        try:
            self.assertRefused(step, 'lockstep', 'realtime ~step')
            self.assertOk(pause, 'set_paused true')
            first = call(RT_SIM + '/get_info')
            self.assertIs(first['paused'], True)
            time.sleep(0.5)  # 12 control periods of wall time
            second, saved = call_all([(RT_SIM + '/get_info', '{}'), (RT_SIM + '/save_state', '{}')])
            self.assertEqual(float(second['sim_time']), float(first['sim_time']), 'the clock moved while paused')
            self.assertEqual(int(second['steps']), int(first['steps']))
            self.assertOk(saved, 'realtime ~save_state')
            self.assertGreater(len(saved['state']), 0)
            reset = call(RT_SIM + '/reset', '{seed: 0}')  # allowed while paused; the clock advances one period
            self.assertOk(reset, 'realtime ~reset')
            self.assertAlmostEqual(stamp(reset['joint_state']['header']), float(first['sim_time']) + 0.04, places=6)
        finally:
            self.assertOk(call(RT_SIM + '/set_paused', '{data: false}'), 'set_paused false')
        # running again: the clock moves on (bounded wait)
        t0 = stamp(reset['joint_state']['header'])
        deadline = time.time() + 10.0
        now = float(call(RT_SIM + '/get_info')['sim_time'])
        while now <= t0 and time.time() < deadline:
            time.sleep(0.1)
            now = float(call(RT_SIM + '/get_info')['sim_time'])
        self.assertGreater(now, t0, 'the clock did not resume')

    def test_12_ground_sim_with_servos(self):
        """The ground sim's plane (rostopic echo ground), the head's height in odom, joint_commands as servo
        targets in rad (rostopic pub), and ~set_fluid refused: the ground has no fluid."""
        marker, odom, fluid = run_all([
            ['rostopic', 'echo', '-n1', GROUND_NS + '/ground'],
            ['rostopic', 'echo', '-n1', GROUND_NS + '/odom'],
            ['rosservice', 'call', GROUND_SIM + '/set_fluid', '{viscosity: 0.1, density: 4000}'],
        ], workers=3)
        marker, odom, fluid = parse_yaml(marker), parse_yaml(odom), parse_yaml(fluid)
        self.assertEqual(int(marker['type']), 1)  # CUBE
        self.assertEqual(marker['header']['frame_id'], 'world')
        self.assertLessEqual(float(marker['pose']['position']['z']) + 0.5 * float(marker['scale']['z']), 1e-9)
        self.assertAlmostEqual(float(odom['pose']['pose']['position']['z']), 0.1, delta=0.003)  # capsule radius
        self.assertRefused(fluid, 'no fluid', 'ground ~set_fluid')

        targets = [0.5, -0.3]
        # Held for ~command_timeout (5 s) after each message; a few messages carry it over the settling time.
        pub = Tool(['rostopic', 'pub', '-r', '5', GROUND_NS + '/joint_commands', 'std_msgs/Float64MultiArray',
                    '{data: [%g, %g]}' % tuple(targets)])
        try:
            deadline = time.time() + 20.0
            positions = None
            while time.time() < deadline:
                js = parse_yaml(run(['rostopic', 'echo', '-n1', GROUND_NS + '/joint_states']))
                positions = floats(js['position'])
                if all(abs(p - t) < 0.1 for p, t in zip(positions, targets)):
                    break
                time.sleep(0.5)
        finally:
            check_result(pub.interrupt(), pub.env, ok_codes=None)
        self.assertTrue(all(abs(p - t) < 0.1 for p, t in zip(positions, targets)),
                        'the servos did not reach %s rad: %s' % (targets, positions))
        info = call(GROUND_SIM + '/get_info')
        self.assertEqual(int(info['rejected_commands']), 0)
        self.assertEqual(float(info['viscosity']), 0.0)
        self.assertEqual((info['medium'], info['actuation']), ('ground', 'position'))

    # ---- the lockstep sim ----

    def test_20_lockstep_step_info_after_command(self):
        """rostopic pub -1 joint_commands, then rostopic echo -n1 step_info (latched): the answer to it."""
        info = call(SIM + '/get_info')
        self.assertEqual(info['mode'], 'lockstep')  # the ROS env refuses realtime sims
        before = float(info['sim_time'])
        period = float(info['control_period'])
        self.assertAlmostEqual(period, 0.04, places=12)

        run(['rostopic', 'pub', '-1', '/swimmer/joint_commands', 'std_msgs/Float64MultiArray',
             '{data: [0.5, -0.5]}'])
        si, after = [parse_yaml(r) for r in run_all([['rostopic', 'echo', '-n1', '/swimmer/step_info'],
                                                       ['rosservice', 'call', SIM + '/get_info', '{}']])]
        self.assertIs(si['accepted'], True, si)
        self.assertAlmostEqual(stamp(si['header']), before + period, places=6, msg=si)
        self.assertEqual(len(si['observation']), int(info['observation_dim']))
        self.assertTrue(math.isfinite(float(si['reward'])))
        self.assertEqual(int(after['steps']), int(info['steps']) + 1)
        self.assertAlmostEqual(float(after['sim_time']), before + period, places=6)

        # a wrong length is rejected, answered with accepted: false at the unchanged stamp, and counted
        run(['rostopic', 'pub', '-1', '/swimmer/joint_commands', 'std_msgs/Float64MultiArray', '{data: [0.5]}'])
        bad, counted = [parse_yaml(r) for r in run_all([['rostopic', 'echo', '-n1', '/swimmer/step_info'],
                                                         ['rosservice', 'call', SIM + '/get_info', '{}']])]
        self.assertIs(bad['accepted'], False, bad)
        self.assertEqual(int(bad['status']), 1, bad)  # REJECTED
        self.assertEqual(int(bad['seq']), 0, bad)  # joint_commands carry no seq
        self.assertTrue(bad['message'].startswith('rejected'), bad['message'])
        self.assertAlmostEqual(stamp(bad['header']), before + period, places=6)
        self.assertEqual(int(counted['rejected_commands']), int(after['rejected_commands']) + 1)
        self.assertEqual(int(counted['steps']), int(after['steps']))

        # step_command: the answer echoes the seq; a refusal says REJECTED by status
        run(['rostopic', 'pub', '-1', '/swimmer/step_command', 'snake_rl/StepCommand', '{seq: 42, effort: [0.5, -0.5]}'])
        si2 = parse_yaml(run(['rostopic', 'echo', '-n1', '/swimmer/step_info']))
        self.assertEqual((int(si2['seq']), int(si2['status'])), (42, 0), si2)  # STEPPED
        self.assertAlmostEqual(stamp(si2['header']), before + 2 * period, places=6, msg=si2)
        run(['rostopic', 'pub', '-1', '/swimmer/step_command', 'snake_rl/StepCommand', '{seq: 43, effort: [0.5]}'])
        bad2 = parse_yaml(run(['rostopic', 'echo', '-n1', '/swimmer/step_info']))
        self.assertEqual((int(bad2['seq']), int(bad2['status'])), (43, 1), bad2)
        self.assertAlmostEqual(stamp(bad2['header']), before + 2 * period, places=6, msg=bad2)

    def test_21_lockstep_services(self):
        """~get_info, ~reset, ~step, ~save_state, ~load_state, ~set_fluid, ~set_paused with their refusals."""
        info = call(SIM + '/get_info')
        self.assertEqual(info['mode'], 'lockstep')
        self.assertEqual(info['joint_names'], ['joint_1', 'joint_2'])
        self.assertEqual((int(info['action_dim']), int(info['observation_dim'])), (2, 8))
        self.assertEqual(int(info['max_episode_steps']), 100)
        self.assertEqual((float(info['viscosity']), float(info['density'])), (0.1, 4000.0))
        self.assertIs(info['paused'], False)

        reset = call(SIM + '/reset', '{seed: 0}')
        self.assertOk(reset, '~reset')
        episode = int(reset['episode'])
        self.assertEqual(len(reset['observation']), 8)
        t = stamp(reset['joint_state']['header'])
        self.assertAlmostEqual(t, float(info['sim_time']) + 0.04, places=6)

        step = call(SIM + '/step', '{command: [0.5, -0.5], steps: 1}')
        self.assertOk(step, '~step')
        self.assertEqual((int(step['steps_taken']), int(step['episode']), int(step['episode_step'])),
                         (1, episode, 1))
        self.assertAlmostEqual(float(step['sim_time']), t + 0.04, places=6)
        self.assertEqual(floats(step['joint_state']['effort']), [75.0, -75.0])  # gear 150 N m x command
        self.assertEqual(step['odom']['child_frame_id'], info['head_frame'])
        step5 = call(SIM + '/step', '{command: [-0.3, 0.3], steps: 5}')
        self.assertOk(step5, '~step 5')
        self.assertEqual((int(step5['steps_taken']), int(step5['episode_step'])), (5, 6))

        # save_state (and a refused ~step, which changes nothing); then away and back to the saved state
        saved, bad_step = call_all([(SIM + '/save_state', '{}'), (SIM + '/step', '{command: [0.5], steps: 1}')])
        self.assertRefused(bad_step, what='~step with a wrong length')
        self.assertOk(saved, '~save_state')
        self.assertEqual((int(saved['episode']), int(saved['episode_step'])), (episode, 6))
        self.assertOk(call(SIM + '/step', '{command: [0.5, 0.5], steps: 3}'), '~step')
        state = '[%s]' % ', '.join(str(int(b)) for b in saved['state'])
        # (with a ~set_fluid outside its domain, refused and changing nothing)
        loaded, foreign, bad_fluid = call_all([(SIM + '/load_state', '{state: %s}' % state),
                                               (SIM + '/load_state', '{state: [1, 2, 3]}'),
                                               (SIM + '/set_fluid', '{viscosity: -1.0, density: 4000.0}')])
        self.assertOk(loaded, '~load_state')
        self.assertEqual(int(loaded['episode_step']), 6)
        self.assertGreater(int(loaded['episode']), episode)  # a new episode
        self.assertEqual(floats(loaded['observation']), floats(step5['observation']))
        self.assertRefused(foreign, what='~load_state of foreign bytes')
        self.assertRefused(bad_fluid, what='~set_fluid viscosity -1')

        # set_fluid applied and set_paused: ~step refused (ignored, counted), ~reset and ~get_info still work;
        # both always put back (the policy's runs check the fluid)
        try:
            fluid, pause = call_all([(SIM + '/set_fluid', '{viscosity: 0.2, density: 3000.0}'),
                                     (SIM + '/set_paused', '{data: true}')])
            self.assertOk(fluid, '~set_fluid')
            self.assertOk(pause, '~set_paused true')
            paused_info, paused_step, paused_reset = call_all([
                (SIM + '/get_info', '{}'), (SIM + '/step', '{command: [0.5, -0.5], steps: 1}'),
                (SIM + '/reset', '{seed: 1}')])
            self.assertEqual((float(paused_info['viscosity']), float(paused_info['density'])), (0.2, 3000.0))
            self.assertIs(paused_info['paused'], True)
            self.assertRefused(paused_step, 'paused', '~step while paused')
            self.assertOk(paused_reset, '~reset while paused')
        finally:
            fluid_back, unpause = call_all([(SIM + '/set_fluid', '{viscosity: 0.1, density: 4000.0}'),
                                            (SIM + '/set_paused', '{data: false}')])
            self.assertOk(fluid_back, '~set_fluid back')
            self.assertOk(unpause, '~set_paused false')
        resumed = call(SIM + '/step', '{command: [0.5, -0.5], steps: 1}')
        self.assertOk(resumed, '~step after resuming')
        self.assertEqual(int(resumed['episode_step']), 1)  # the episode the paused ~reset began

    # ---- the policy node ----

    def test_30_policy_refusals_while_idle(self):
        """Everything but ~start and ~get_status is refused while idle, with the reason; ~status is latched."""
        self.addCleanup(self.leave_policy_idle)
        requests = [
            (POLICY + '/get_status', '{}'),
            (POLICY + '/pause', '{}'),
            (POLICY + '/resume', '{}'),
            (POLICY + '/stop', '{}'),
            (POLICY + '/save_checkpoint', '{name: best}'),
            (POLICY + '/load_checkpoint', '{path: /nonexistent/best.ckpt}'),
            (POLICY + '/evaluate', '{episodes: 10, deterministic: true}'),
            (POLICY + '/start', '{algorithm: ppo, config: "agent: {no_such_key: 1}", total_steps: 3000, seed: 1}'),
        ]
        status, got, pause, resume, stop, save, load, evaluate, bad_start = [parse_yaml(r) for r in run_all(
            [['rostopic', 'echo', '-n1', POLICY + '/status']] + [['rosservice', 'call', s, q] for s, q in requests])]
        self.assertEqual(status['state'], 'idle')
        self.assertEqual(got['status']['state'], 'idle')
        self.assertRefused(pause, 'while idle', '~pause while idle')
        self.assertRefused(resume, what='~resume while idle')
        self.assertRefused(stop, what='~stop while idle')
        self.assertRefused(save, what='~save_checkpoint while idle')
        self.assertRefused(load, what='~load_checkpoint while idle')
        self.assertRefused(evaluate, what='~evaluate while idle')
        self.assertRefused(bad_start, 'no_such_key', '~start with an unknown config key')
        self.assertEqual(bad_start['run_dir'], '')
        self.assertEqual(self.policy_status()['state'], 'idle')
        self.policy_idle = True

    def test_31_policy_lifecycle(self):
        """start, pause, checkpoints by name (bad names refused), evaluate, resume, ~episode and ~status during
        training, load_checkpoint while training, stop."""
        self.addCleanup(self.leave_policy_idle)
        episode_echo = Tool(['rostopic', 'echo', '-n1', POLICY + '/episode'])  # listening before the run
        self.addCleanup(episode_echo.result)  # ends it if still running
        start = call(POLICY + '/start', LONG_RUN)
        self.assertOk(start, '~start')
        self.assertOk(call(POLICY + '/pause', '{}'), '~pause')
        run_id, run_dir = start['run_id'], start['run_dir']
        self.assertTrue(run_id.startswith('ppo_'), run_id)
        self.assertEqual(run_dir, os.path.join(RUN_ROOT, run_id))

        # refusals change nothing: in parallel, with the checkpoint by name and a first status
        again, pause_again, bad1, bad2, save, paused = call_all([
            (POLICY + '/start', LONG_RUN),
            (POLICY + '/pause', '{}'),
            (POLICY + '/save_checkpoint', "{name: '../x'}"),
            (POLICY + '/save_checkpoint', "{name: 'a/b'}"),
            (POLICY + '/save_checkpoint', '{name: best}'),
            (POLICY + '/get_status', '{}'),
        ])
        self.assertRefused(again, 'cannot start', 'a second ~start')
        self.assertRefused(pause_again, what='~pause while paused')
        for name, bad in (('../x', bad1), ('a/b', bad2)):
            self.assertRefused(bad, what='~save_checkpoint %s' % name)
            self.assertEqual(bad['path'], '')
        self.assertFalse(os.path.exists(os.path.join(run_dir, 'x.ckpt')))
        self.assertOk(save, '~save_checkpoint best')
        self.assertEqual(save['path'], os.path.join(run_dir, 'checkpoints', 'best.ckpt'))
        self.assertTrue(os.path.isfile(save['path']))
        paused = paused['status']
        self.assertEqual(paused['state'], 'paused')
        self.assertLess(int(paused['step']), 60000, 'the run ended before ~pause: %s' % paused)

        evaluation = call(POLICY + '/evaluate', '{episodes: 10, deterministic: true}')
        self.assertOk(evaluation, '~evaluate')
        returns = floats(evaluation['returns'])
        self.assertEqual(len(returns), 10)
        self.assertEqual([int(n) for n in evaluation['lengths']], [100] * 10)
        self.assertAlmostEqual(float(evaluation['mean_return']), sum(returns) / 10, places=9)
        still = self.policy_status()
        self.assertEqual((still['state'], int(still['step'])), ('paused', int(paused['step'])),
                         'paused means paused')
        self.load_checkpoint_documented(save['path'], 'paused', 'paused', int(paused['step']))

        self.assertOk(call(POLICY + '/resume', '{}'), '~resume')
        resume_again, status, missing = run_all([
            ['rosservice', 'call', POLICY + '/resume', '{}'],
            ['rostopic', 'echo', '-n1', POLICY + '/status'],
            ['rosservice', 'call', POLICY + '/load_checkpoint', '{path: /nonexistent/best.ckpt}']])
        self.assertRefused(parse_yaml(resume_again), what='~resume while training')
        status = parse_yaml(status)
        self.assertEqual((status['run_id'], status['algorithm'], int(status['total_steps'])),
                         (run_id, 'ppo', 60000))
        self.assertRefused(parse_yaml(missing), what='~load_checkpoint of a missing file')

        # ~episode during training (the echo has been listening since before ~start)
        ep = parse_yaml(check_result(episode_echo.finish(TOOL_TIMEOUT), episode_echo.env))
        self.assertGreaterEqual(int(ep['episode']), 1)
        self.assertEqual(int(ep['length']), 100)
        self.assertEqual(int(ep['step']) % 100, 0)
        self.assertTrue(math.isfinite(float(ep['episode_return'])))

        # back to the checkpoint while training: the counters come back (the run trains on from there)
        load = call(POLICY + '/load_checkpoint', '{path: %s}' % save['path'])
        self.assertOk(load, '~load_checkpoint while training')
        self.assertIn('step %d' % int(paused['step']), load['message'])

        self.assertOk(call(POLICY + '/stop', '{}'), '~stop')
        self.wait_for_state(['idle'], 10.0)  # the reply may come before the checkpoint is written
        self.assertRefused(call(POLICY + '/stop', '{}'), what='~stop while idle')
        self.assertTrue(os.path.isfile(os.path.join(run_dir, 'checkpoints', 'stopped.ckpt')))
        self.policy_idle = True
        shutil.rmtree(run_dir, ignore_errors=True)

    def test_32_policy_run_recorded_by_rosbag(self):
        """rosbag record of ~episode over a short run: the bag holds every episode of episodes.csv."""
        self.addCleanup(self.leave_policy_idle)
        bag_dir = tempfile.mkdtemp(prefix='stock_tools_bag_')
        self.addCleanup(shutil.rmtree, bag_dir, True)
        bag = os.path.join(bag_dir, 'episodes.bag')
        recorder = Tool(['rosbag', 'record', '__name:=stock_tools_record', '-O', bag, POLICY + '/episode'])
        self.addCleanup(recorder.interrupt)

        # The recorder must be connected (not only registered) before the first episode ends: the publisher's
        # own connection list (rosnode info) says so.
        connection = re.compile(r'\* topic: %s/episode\s*\n\s*\* to: /stock_tools_record\s*\n' % POLICY)
        deadline = time.time() + 60.0
        node_info = ''
        while time.time() < deadline and recorder.running():
            node_info = run(['rosnode', 'info', POLICY]).stdout
            if connection.search(node_info):
                break
            time.sleep(0.2)
        if not recorder.running():
            self.fail('rosbag record ended\n' + recorder.interrupt().describe())
        self.assertTrue(connection.search(node_info), 'rosbag record did not connect to %s/episode:\n%s\n%s' %
                        (POLICY, node_info, recorder.stdout() + recorder.stderr()))

        start = call(POLICY + '/start', SMALL_RUN)
        self.assertOk(start, '~start')
        run_dir = start['run_dir']
        done = self.wait_for_state(('done',), 120.0)
        self.assertEqual((int(done['step']), int(done['episode'])), (3000, 30))
        status = echo(POLICY + '/status')  # latched, and published at once when the run ended
        self.assertEqual((status['state'], status['run_id']), ('done', start['run_id']))

        result = check_result(recorder.interrupt(), recorder.env, ok_codes=None)
        self.assertFalse(result.timed_out, result.describe())
        self.assertTrue(os.path.isfile(bag), 'no bag written\n' + result.describe())

        # the bag through rosbag info and rostopic echo -b -p ...
        info, echoed = run_all([['rosbag', 'info', '--yaml', bag],
                                ['rostopic', 'echo', '-b', bag, '-p', POLICY + '/episode']])
        info = yaml.safe_load(info.stdout)
        self.assertEqual([(t['topic'], t['type']) for t in info['topics']],
                         [(POLICY + '/episode', 'snake_rl/EpisodeStats')])
        rows = list(csv.DictReader(echoed.stdout.splitlines()))
        from_echo = [(int(r['field.episode']), int(r['field.step']), float(r['field.episode_return']),
                      int(r['field.length'])) for r in rows]
        # ... and through the rosbag Python API: the same values
        try:
            import rosbag
        except ImportError as e:
            self.fail('the rosbag Python API cannot be imported (%s): its Python package (python3-rosbag) is '
                      'missing' % e)
        with rosbag.Bag(bag) as b:
            from_api = [(m.episode, m.step, m.episode_return, m.length)
                        for _, m, _ in b.read_messages(topics=[POLICY + '/episode'])]
        self.assertEqual(from_echo, from_api)

        # the run's episodes.csv: every episode, the same returns (its 10 significant digits), lengths, steps
        with open(os.path.join(run_dir, 'episodes.csv')) as f:
            logged = list(csv.DictReader(f))
        self.assertEqual(len(logged), 30)
        self.assertEqual(len(from_api), len(logged),
                         'the bag has %d episodes, episodes.csv %d' % (len(from_api), len(logged)))
        for (episode, step, ret, length), row in zip(from_api, logged):
            self.assertEqual((episode, step, length), (int(row['episode']), int(row['step']), int(row['length'])),
                             row)
            self.assertTrue(math.isclose(ret, float(row['return']), rel_tol=1e-9, abs_tol=1e-12),
                            'episode %d: return %r in the bag, %s in episodes.csv' % (episode, ret, row['return']))
        with open(os.path.join(run_dir, 'evaluations.csv')) as f:
            evaluations = list(csv.DictReader(f))
        self.assertEqual(int(evaluations[-1]['step']), 3000)
        self.assertTrue(os.path.isfile(os.path.join(run_dir, 'checkpoints', 'final.ckpt')))

        # the final checkpoint into the done run: no budget left, so it stays done
        self.load_checkpoint_documented(os.path.join(run_dir, 'checkpoints', 'final.ckpt'), 'done', 'done', 3000)

        self.assertOk(call(POLICY + '/stop', '{}'), '~stop a done run')
        self.wait_for_state(['idle'], 10.0)
        self.policy_idle = True
        shutil.rmtree(run_dir, ignore_errors=True)


    # ---- the deploy node, on the realtime sim ----

    def test_40_deploy_node(self):
        """snake_deploy (as rosrun starts it) on a checkpoint of the train tool: ~get_status and ~status as
        docs/ROS_API.md prints them, joint_commands at the sim's rate, and Ctrl-C ends it cleanly with a stop."""
        out = tempfile.mkdtemp(prefix='stock_tools_deploy_')
        try:
            run(['rosrun', PKG, 'train', '--algorithm', 'random', '--env', 'swimmer', '--steps', '200', '--seed', '1',
                 '--out', os.path.join(out, 'run'), '--quiet', '--set', 'trainer.eval_every=0', '--set',
                 'trainer.eval_episodes=1'], timeout=60.0)
            checkpoint = os.path.join(out, 'run', 'checkpoints', 'final.ckpt')
            self.assertTrue(os.path.isfile(checkpoint))
            node = Tool(['rosrun', PKG, 'snake_deploy', '__name:=snake_deploy', '_checkpoint:=' + checkpoint,
                         '_sim_ns:=' + RT_NS.lstrip('/')])
            try:
                status = parse_yaml(run(['rosservice', 'call', '--wait', '/snake_deploy/get_status', '{}']))['status']
                deadline = time.time() + 20.0
                while int(status['step']) == 0 and time.time() < deadline:
                    time.sleep(0.5)
                    status = call('/snake_deploy/get_status')['status']
                self.assertEqual((status['state'], status['algorithm'], status['run_id']),
                                 ('deploying', 'random', checkpoint))
                self.assertGreater(int(status['step']), 0, 'no joint_commands sent within 20 s')
                latched = echo('/snake_deploy/status')
                self.assertEqual(latched['state'], 'deploying')
                command = echo(RT_NS + '/joint_commands')
                self.assertEqual(len(command['data']), 2)
            finally:
                result = check_result(node.interrupt(), node.env, ok_codes=None)
            self.assertEqual(result.returncode, 0, result.describe())
            self.assertIn('stop command sent', result.stdout + result.stderr)
        finally:
            shutil.rmtree(out, ignore_errors=True)


if __name__ == '__main__':
    import rostest
    rostest.rosrun(PKG, NAME, StockToolsTest)
