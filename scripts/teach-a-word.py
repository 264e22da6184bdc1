#!/usr/bin/env python3
"""Learning from the dialogue, measured: docs/reports/learning-at-a-site.md.

A word of place the shipped models never learned ("closer": no corpus instruction says it)
is asked about wherever it is said. A simulated operator answers each question the way a
person who means "the nearer one" would (the compositional interpreter's reading of the
command names that thing; the answer given is the question's own phrase for it), at a
fresh site directory. The models are retrained with the answers (`train --with-dialogue`),
first after one answer, then after one per scenario and class, and the weights the word
learned are tabled (`weights --site`).

Usage: scripts/teach-a-word.py [--word closer] [--out docs/reports/learning-at-a-site.md]
Runs the release build of grounding-service from the repository root (about 3 minutes).
"""

import argparse
import json
import pathlib
import subprocess
import tempfile

ROOT = pathlib.Path(__file__).resolve().parent.parent
BINARY = ROOT / "target" / "release" / "grounding-service"
CLASSES = ["cone", "barrel", "crate", "box", "pelican case", "gas can", "tire", "chair", "bin"]


def run(*args):
    out = subprocess.run([str(BINARY), *args], cwd=ROOT, capture_output=True, text=True)
    if out.returncode != 0:
        raise SystemExit(f"grounding-service {' '.join(args)}: {out.stderr.strip()}")
    return out.stdout


def ground(scenario, *said, model=None, site=None):
    args = ["ground", "--scenario", str(scenario)]
    if model:
        args += ["--model", model]
    if site:
        args += ["--site", str(site)]
    return [json.loads(line) for line in run(*args, *said).splitlines()]


def teach(site, scenario, utterance):
    """Asks; answers as an operator meaning the nearer one would. The answer, or None."""
    asked = ground(scenario, utterance, site=site)[0]
    if asked["kind"] != "ambiguous":
        return None
    meant = ground(scenario, utterance, model="rules")[0]
    if meant["kind"] != "command":
        return None
    target = meant["actions"][0]["target"]
    ambiguity = asked["ambiguity"]
    if target not in ambiguity["candidates"]:
        return None
    answer = ambiguity["phrases"][ambiguity["candidates"].index(target)]
    done = ground(scenario, utterance, answer, site=site)[1]
    return answer if done["kind"] == "command" else None


def retrain_and_table(site, word):
    trained = run("train", "--with-dialogue", str(site), "--out", str(site))
    table = run("weights", "--words", word, "--top", "4", "--site", str(site))
    return trained.strip(), table.split("\n", 2)[2].strip()


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--word", default="closer")
    parser.add_argument("--out", default="docs/reports/learning-at-a-site.md")
    args = parser.parse_args()
    subprocess.run(["cargo", "build", "--release", "-q", "-p", "grounding-service"], cwd=ROOT, check=True)
    scenarios = sorted((ROOT / "scenarios").glob("*.toml"))
    shipped = run("weights", "--words", args.word, "--top", "4").split("\n", 2)[2].strip()
    with tempfile.TemporaryDirectory() as tmp:
        site = pathlib.Path(tmp) / "site"
        first = ROOT / "scenarios" / "two-cones.toml"
        said = f"go to the {args.word} cone"
        first_answer = teach(site, first, said)
        if first_answer is None:
            raise SystemExit(f"{said!r} was not asked about in {first.name}")
        _, after_one = retrain_and_table(site, args.word)
        # From a fresh site again: one answer per scenario and class asked about.
        site = pathlib.Path(tmp) / "site-all"
        answers = []
        for scenario in scenarios:
            try:
                ground(scenario, "report")
            except SystemExit:
                continue  # not a scenario (experiments.toml lists experiments)
            for cls in CLASSES:
                utterance = f"go to the {args.word} {cls}"
                answer = teach(site, scenario, utterance)
                if answer:
                    answers.append((scenario.name, utterance, answer))
        _, after_all = retrain_and_table(site, args.word)
    rows = "\n".join(f"| {s} | {u} | {a} |" for s, u, a in answers)
    doc = f"""# Learning at a site: a word taught by operators' answers

Produced by `scripts/teach-a-word.py --word {args.word}`. A site directory
(`grounding-service serve --site DIR`, `operator-hub serve --site DIR`) records each answer
to a robot's question as an annotated example (`DIR/dialogue.jsonl`: the utterance asked
about, the world as the robot saw it, and each phrase's grounding with the thing the operator
chose); `grounding-service train --with-dialogue DIR --out DIR` retrains the models with them
beside the corpus, and the site grounds with the retrained models from then on. An answer to
an utterance that is ambiguous in itself ("go to the cone" with two cones in sight) is not
recorded: which one the operator chose says nothing of what the words mean.

"{args.word}" is in the lexicon but in no corpus instruction, so the shipped models have no
weights for it, and the ADCG asks wherever it is said ("I have not learned what
"{args.word}" means yet. Did you mean …?"). Here a simulated operator answers as a person who
means "the nearer one" would (the compositional interpreter's reading of the command picks
that thing; the answer is the question's own phrase for it).

## The shipped models

{shipped}

## After one answer

"{said}" in `two-cones.toml`, answered "{first_answer}". The nearer cone there is also the
right one, and one example cannot tell the two apart: every observation the chosen cone had
weighs the same.

{after_one}

## After {len(answers)} answers, one per scenario and class asked about

In some of these worlds the nearer thing is on the left, in others on the right: what the
answers share is the distance.

{after_all}

| scenario | said | answered |
|---|---|---|
{rows}
"""
    (ROOT / args.out).write_text(doc)
    print(f"{len(answers)} answers; written to {args.out}")


if __name__ == "__main__":
    main()
