"""End-to-end check of the operator console in headless Chromium (Playwright).

Run by tests/tests/console.rs against a running fleet; usable by hand too:

    python tests/browser/console_e2e.py --url http://127.0.0.1:8080 --check fleet \
        --robots husky,ur5,roman --screenshot docs/console-field.png
    python tests/browser/console_e2e.py --url http://127.0.0.1:8080 --check question \
        --screenshot docs/console-question.png

`fleet`: signs in, waits until every robot is on the roster and the map holds objects.
`say`: signs in, sends --text, waits for a conversation line containing --expect.
`question`: signs in, sends "drive to the cone", waits for the question and its candidate
buttons, clicks the first, and waits until the robot says it reached the cone.
Exits 0 on success; otherwise prints what it saw and exits 1.
"""

import argparse
import json
import sys

from playwright.sync_api import sync_playwright

CHROMIUM = "/usr/bin/chromium"


def fleet_state(page):
    """What the page knows, read from its own state (not its pixels)."""
    return page.evaluate(
        """() => ({
            robots: [...fleet.robots.values()].map(r => ({robot: r.robot, alive: r.alive, pose: r.pose})),
            objects: [...fleet.objects.values()].filter(o => o.category === "object").map(o => o.object_type),
            log: [...document.querySelectorAll('#log li')].map(li => li.textContent),
            choices: [...document.querySelectorAll('#choices button')].map(b => b.textContent),
        })"""
    )


def refused_sign_in(page, operator):
    """A wrong password is refused with a message, and the command box stays shut."""
    page.fill("#operator", operator)
    page.fill("#password", "not-the-password")
    page.click("#sign-in button")
    page.wait_for_function(
        "() => [...document.querySelectorAll('#log li')].some(li => li.textContent.includes('wrong password'))",
        timeout=10_000,
    )
    assert page.locator("#utterance").is_disabled(), "signed in with a wrong password"


def sign_in(page, operator, password):
    page.fill("#operator", operator)
    if password:
        page.fill("#password", password)
    page.click("#sign-in button")
    page.wait_for_selector("#utterance:not([disabled])", timeout=10_000)


def check_fleet(page, robots):
    page.wait_for_function(
        """(names) => names.every(n => fleet.robots.has(n) && fleet.robots.get(n).pose)
                     && [...fleet.objects.values()].some(o => o.category === 'object')""",
        arg=robots,
        timeout=30_000,
    )
    rows = page.locator("#roster tbody tr").count()
    assert rows >= len(robots), f"roster shows {rows} rows"
    # The map has been painted with something other than the background.
    painted = page.evaluate(
        """() => { const c = document.getElementById('map');
                   const d = c.getContext('2d').getImageData(0, 0, c.width, c.height).data;
                   const colours = new Set();
                   for (let i = 0; i < d.length; i += 4 * 97) colours.add((d[i] << 16) | (d[i+1] << 8) | d[i+2]);
                   return colours.size; }"""
    )
    assert painted > 5, f"the map has only {painted} colours"


def check_question(page, robot, observer, question_shot):
    # The cones reach the world model through the robot's camera: wait until both are known.
    page.wait_for_function(
        "() => [...fleet.objects.values()].filter(o => o.object_type === 'cone').length >= 2",
        timeout=30_000,
    )
    page.fill("#utterance", "drive to the cone")
    page.click("#send")
    page.wait_for_selector("#choices button", timeout=30_000)
    choices = page.locator("#choices button")
    assert choices.count() >= 2, f"{choices.count()} candidate buttons"
    texts = [choices.nth(i).text_content() for i in range(choices.count())]
    # The candidates are highlighted on the map too: the page keeps the question.
    pending = page.evaluate("() => question && question.candidates.length")
    assert pending == len(texts), f"question on the map: {pending}, buttons {texts}"
    if observer is not None:
        # Another operator sees the command and the question, but the choice is not theirs.
        observer.wait_for_function(
            "() => [...document.querySelectorAll('#log li')].some(li => li.textContent.includes('drive to the cone'))",
            timeout=10_000,
        )
        assert observer.locator("#choices button").count() == 0, "the observer was asked"
    page.wait_for_timeout(600)
    if question_shot:
        page.screenshot(path=question_shot)
    choices.first.click()
    page.wait_for_function(
        "() => [...document.querySelectorAll('#log li')].some(li => li.textContent.includes('I reached'))",
        timeout=90_000,
    )
    page.wait_for_function(
        "() => document.querySelectorAll('#choices button').length === 0", timeout=5_000
    )
    return texts


def check_say(page, text, expect):
    page.fill("#utterance", text)
    page.click("#send")
    page.wait_for_function(
        "(needle) => [...document.querySelectorAll('#log li')].some(li => li.textContent.includes(needle))",
        arg=expect,
        timeout=60_000,
    )


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--url", required=True)
    ap.add_argument("--check", choices=["fleet", "question", "say"], required=True)
    ap.add_argument("--text")
    ap.add_argument("--expect")
    ap.add_argument("--robots", default="husky")
    ap.add_argument("--operator", default="alice")
    ap.add_argument("--password", default="")
    ap.add_argument("--screenshot")
    ap.add_argument("--question-screenshot")
    ap.add_argument("--observer", help="a second operator, signed in alongside")
    ap.add_argument("--observer-password", default="")
    ap.add_argument("--refuse-wrong-password", action="store_true")
    args = ap.parse_args()
    with sync_playwright() as p:
        browser = p.chromium.launch(executable_path=CHROMIUM, headless=True, args=["--no-sandbox"])
        page = browser.new_page(viewport={"width": 1400, "height": 860})
        errors = []
        page.on("pageerror", lambda e: errors.append(str(e)))
        try:
            page.goto(args.url)
            page.wait_for_selector("#link-state.online", timeout=10_000)
            if args.refuse_wrong_password:
                refused_sign_in(page, args.operator)
            sign_in(page, args.operator, args.password)
            observer = None
            if args.observer:
                observer = browser.new_page(viewport={"width": 1400, "height": 860})
                observer.on("pageerror", lambda e: errors.append(str(e)))
                observer.goto(args.url)
                observer.wait_for_selector("#link-state.online", timeout=10_000)
                sign_in(observer, args.observer, args.observer_password)
            result = {}
            if args.check == "fleet":
                check_fleet(page, args.robots.split(","))
            elif args.check == "say":
                check_say(page, args.text, args.expect)
            else:
                result["choices"] = check_question(
                    page, args.robots.split(",")[0], observer, args.question_screenshot
                )
            assert not errors, f"page errors: {errors}"
            page.wait_for_timeout(500)
            if args.screenshot:
                page.screenshot(path=args.screenshot)
            result["state"] = fleet_state(page)
            print(json.dumps(result))
        except Exception as e:  # noqa: BLE001 - report what the page showed, whatever failed
            try:
                print(json.dumps({"error": str(e), "page_errors": errors, "state": fleet_state(page)}))
                if args.screenshot:
                    page.screenshot(path=args.screenshot + ".failed.png")
            except Exception:  # noqa: BLE001
                print(json.dumps({"error": str(e), "page_errors": errors}))
            sys.exit(1)
        finally:
            browser.close()


if __name__ == "__main__":
    main()
