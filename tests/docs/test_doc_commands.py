#!/usr/bin/env python3
"""The documented-commands test on pages made for it (tests/docs/README.md): what it extracts,
what its rules do, and that a command that fails, hangs or ends too early fails it with its file,
line and command. Needs root (the pages run in namespaces of their own), like the test itself."""
import os
import subprocess
import sys
import tempfile
import textwrap
import unittest

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)
import doc_commands  # noqa: E402

SCRIPTS = {
    "ok.sh": "echo ok \"$@\"\n",
    "fail.sh": "echo failing >&2; exit \"${1:-1}\"\n",
    # Runs until Ctrl-C (SIGINT), then exits 0, as a server does.
    "forever.sh": "trap 'echo interrupted; exit 0' INT\nwhile :; do sleep 0.1; done\n",
    "writes.sh": "echo x > written.txt && test -f written.txt\n",
}

RULES_HEAD = textwrap.dedent("""\
    import collections
    Rule = collections.namedtuple("Rule", "file command skip sub interrupt timeout setup whole",
                                  defaults=("", (), 0, 0, (), False))
    """)


class Page:
    """A source tree with scripts/, one page docs/page.md and a rules file."""

    def __init__(self, page, rules=""):
        self.dir = tempfile.mkdtemp(prefix="kudaku-doctest-")
        os.makedirs(os.path.join(self.dir, "scripts"))
        os.makedirs(os.path.join(self.dir, "docs"))
        os.makedirs(os.path.join(self.dir, "build"))
        for name, body in SCRIPTS.items():
            path = os.path.join(self.dir, "scripts", name)
            with open(path, "w") as f:
                f.write("#!/usr/bin/env bash\n" + body)
            os.chmod(path, 0o755)
        with open(os.path.join(self.dir, "docs", "page.md"), "w") as f:
            f.write(textwrap.dedent(page))
        self.rules = os.path.join(self.dir, "rules.py")
        with open(self.rules, "w") as f:
            f.write(RULES_HEAD + "RULES = [\n" + textwrap.dedent(rules) + "]\n")

    def commands(self):
        cs = doc_commands.extract(os.path.join(self.dir, "docs", "page.md"), "docs/page.md")
        stale = doc_commands.apply_rules(cs, doc_commands.load_rules(self.rules))
        return cs, stale

    def add(self, rel, text):
        """Another page of the tree (e.g. docs/other.md)."""
        with open(os.path.join(self.dir, rel), "w") as f:
            f.write(textwrap.dedent(text))
        return self

    def run(self, *args, pages=("docs/page.md",)):
        docs = [a for rel in pages for a in ("--docs", rel)]
        p = subprocess.run([sys.executable, os.path.join(HERE, "doc_commands.py"), "--source", self.dir,
                            "--build", os.path.join(self.dir, "build"), "--rules", self.rules,
                            *docs, *args], capture_output=True, text=True, timeout=120)
        return p.returncode, p.stdout + p.stderr


class Extraction(unittest.TestCase):
    def test_blocks_lines_and_inline_commands_are_found_with_their_lines(self):
        cs, _ = Page("""\
            # A page

            ```sh
            scripts/ok.sh one   # a comment
            # only a comment
            scripts/ok.sh two \\
                --more
            ```

            Run `scripts/ok.sh three` or `bash scripts/ok.sh four`; `scripts/ok.sh` alone is a name,
            `kudaku-tool --hand` an option and `build/` a directory.

                scripts/ok.sh five

            ```text
            output, not a command
            $ scripts/ok.sh six
            ```

            ```yaml
            key: value
            ```
            """).commands()
        self.assertEqual([(c.line, c.text) for c in cs],
                         [(4, "scripts/ok.sh one   # a comment"), (6, "scripts/ok.sh two \\\n--more"),
                          (10, "scripts/ok.sh three"), (10, "bash scripts/ok.sh four"),
                          (13, "scripts/ok.sh five"), (17, "scripts/ok.sh six")])
        self.assertEqual([c.inline for c in cs], [False, False, True, True, False, False])

    def test_a_synopsis_with_placeholders_is_not_run_and_says_why(self):
        cs, _ = Page("""\
            `scripts/ok.sh FILE.mcap`, `scripts/ok.sh [SECONDS=30]`, `scripts/ok.sh a|b`,
            `scripts/ok.sh --set x=[0,0,1]`, `scripts/ok.sh 'a|b' "[x]"`
            """).commands()
        self.assertEqual([c.skip != "" for c in cs], [True, True, True, False, False])
        self.assertIn("'FILE.mcap' is a placeholder", cs[0].skip)

    def test_rules_skip_substitute_and_a_stale_rule_is_reported(self):
        cs, stale = Page("""\
            ```sh
            scripts/ok.sh --duration 60
            scripts/ok.sh needs hardware
            ```
            """, rules="""\
            Rule("docs/page.md", "scripts/ok.sh --duration", sub=(("--duration 60", "--duration 1"),)),
            Rule("*", "scripts/ok.sh needs", skip="needs a device"),
            Rule("docs/page.md", "scripts/ok.sh gone", skip="a command no longer printed"),
            """).commands()
        self.assertEqual(cs[0].run, "scripts/ok.sh --duration 1")
        self.assertEqual(cs[1].skip, "needs a device")
        self.assertEqual([r.command for r in stale], ["scripts/ok.sh gone"])

    def test_the_same_command_twice_runs_once(self):
        cs, _ = Page("""\
            `bash scripts/ok.sh x` and again `bash scripts/ok.sh x`
            """).commands()
        self.assertEqual(cs[0].skip, "")
        self.assertEqual(cs[1].skip, "the same command as docs/page.md:1, run there")


@unittest.skipUnless(os.geteuid() == 0, "the pages run in namespaces of their own: root only")
class Running(unittest.TestCase):
    def test_a_page_whose_commands_run_passes_and_lists_them(self):
        rc, out = Page("""\
            ```sh
            scripts/forever.sh &
            scripts/ok.sh hello
            scripts/writes.sh
            ```

            `scripts/ok.sh FILE` is a synopsis; `scripts/forever.sh --until-ctrl-c` stops on Ctrl-C.
            """, rules="""\
            Rule("docs/page.md", "scripts/forever.sh --until-ctrl-c", interrupt=1),
            """).run()
        self.assertEqual(rc, 0, out)
        self.assertIn("Commands run (4):", out)
        self.assertIn("docs/page.md:3: scripts/ok.sh hello", out)
        self.assertIn("Commands not run (1), with the reason:", out)
        self.assertIn("docs/page.md:7: scripts/ok.sh FILE   [a synopsis: 'FILE' is a placeholder]", out)

    def test_what_a_page_writes_does_not_stay_in_the_tree(self):
        page = Page("""\
            ```sh
            scripts/writes.sh
            ```
            """)
        rc, out = page.run()
        self.assertEqual(rc, 0, out)
        self.assertFalse(os.path.exists(os.path.join(page.dir, "written.txt")))

    def test_a_failing_command_fails_with_its_file_line_command_and_exit_code(self):
        rc, out = Page("""\
            Some text.

            ```sh
            scripts/ok.sh first
            scripts/fail.sh 3
            scripts/ok.sh never reached
            ```
            """).run()
        self.assertEqual(rc, 1, out)
        self.assertIn("docs/page.md:5: 'scripts/fail.sh 3': exit code 3", out)
        self.assertIn("failing", out)  # its output

    def test_a_command_that_does_not_end_fails_with_its_time_limit(self):
        rc, out = Page("""\
            ```sh
            scripts/forever.sh
            ```
            """, rules="""\
            Rule("docs/page.md", "scripts/forever.sh", timeout=1),
            """).run()
        self.assertEqual(rc, 1, out)
        self.assertIn("docs/page.md:2: 'scripts/forever.sh': ran longer than 1 s", out)

    def test_a_command_that_should_run_until_ctrl_c_but_ends_early_fails(self):
        rc, out = Page("""\
            ```sh
            scripts/fail.sh 2
            ```
            """, rules="""\
            Rule("docs/page.md", "scripts/fail.sh 2", interrupt=5),
            """).run()
        self.assertEqual(rc, 1, out)
        self.assertIn("docs/page.md:2: 'scripts/fail.sh 2': exit code 2 (before the Ctrl-C due at 5 s)", out)

    def test_a_background_command_that_dies_fails_its_block(self):
        rc, out = Page("""\
            ```sh
            scripts/fail.sh 4 &
            sleep 1
            ```
            """).run()
        self.assertEqual(rc, 1, out)
        self.assertIn("docs/page.md:2: 'scripts/fail.sh 4 &': the background command ended early with exit code 4", out)

    def test_a_program_that_does_not_exist_fails_even_when_not_run(self):
        rc, out = Page("""\
            `scripts/gone.sh FILE` and

            ```sh
            scripts/missing.sh now
            ```
            """).run()
        self.assertEqual(rc, 1, out)
        self.assertIn("docs/page.md:1: 'scripts/gone.sh FILE' (not run: a synopsis: 'FILE' is a placeholder): "
                      "scripts/gone.sh does not exist", out)
        self.assertIn("docs/page.md:4: 'scripts/missing.sh now'", out)

    def test_only_and_except_run_and_judge_their_pages_alone(self):
        page = Page("""\
            ```sh
            scripts/ok.sh on the page
            ```
            """, rules="""\
            Rule("docs/other.md", "scripts/ok.sh gone", skip="old"),
            """).add("docs/other.md", """\
            ```sh
            scripts/fail.sh 5
            ```
            """)
        both = ("docs/page.md", "docs/other.md")
        rc, out = page.run("--except", "docs/other.md", pages=both)
        self.assertEqual(rc, 0, out)
        self.assertIn("docs/page.md:2: scripts/ok.sh on the page", out)
        self.assertNotIn("docs/other.md", out)
        rc, out = page.run("--only", "docs/other.md", pages=both)
        self.assertEqual(rc, 1, out)
        self.assertIn("docs/other.md:2: 'scripts/fail.sh 5': exit code 5", out)
        self.assertIn("the rule ('docs/other.md', 'scripts/ok.sh gone') matches no command any more", out)
        self.assertNotIn("docs/page.md:2", out)
        rc, out = page.run("--only", "docs/none.md", pages=both)
        self.assertEqual(rc, 2, out)
        self.assertIn("--only/--except docs/none.md: not a page", out)

    def test_a_stale_rule_fails(self):
        rc, out = Page("""\
            `scripts/ok.sh now`
            """, rules="""\
            Rule("docs/page.md", "scripts/ok.sh then", skip="old"),
            """).run()
        self.assertEqual(rc, 1, out)
        self.assertIn("the rule ('docs/page.md', 'scripts/ok.sh then') matches no command any more", out)


if __name__ == "__main__":
    unittest.main(verbosity=2)
