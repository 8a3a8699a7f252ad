#!/usr/bin/python3
# SPDX-License-Identifier: MIT
# ksurvey-browser.py - a participant in a real browser: Debian's headless
# Chromium, driven by chromium-driver through python3-selenium, takes a
# whole questionnaire on a ksurvey server at 127.0.0.1:PORT: plays each
# video, ticks boxes, picks scores, types a comment, submits, and takes a
# screenshot of an item page.  Prints PASS/FAIL lines (see
# ksurvey-client.py); the answers it gave go to answers.tsv for the
# shell test to compare with the export.
#
#   ksurvey-browser.py PORT TOKEN PROFILE_DIR SCREENSHOT
import sys
import time

from selenium import webdriver
from selenium.webdriver.chrome.service import Service
from selenium.webdriver.common.by import By
from selenium.webdriver.support.ui import WebDriverWait


def check(cond, desc, why=""):
    print(("PASS " + desc) if cond else ("FAIL %s: %s" % (desc, why)), flush=True)
    return cond


def main(port, token, profile, shot):
    o = webdriver.ChromeOptions()
    o.binary_location = "/usr/bin/chromium"
    for a in ("--headless", "--no-sandbox", "--disable-gpu", "--disable-background-networking",
              "--disable-component-update", "--disable-sync", "--no-first-run",
              "--disable-default-apps", "--disable-extensions", "--mute-audio",
              "--autoplay-policy=no-user-gesture-required", "--window-size=1000,1400",
              "--user-data-dir=" + profile):
        o.add_argument(a)
    d = webdriver.Chrome(service=Service("/usr/bin/chromedriver"), options=o)
    d.set_page_load_timeout(30)
    wait = WebDriverWait(d, 30)
    answers = []
    try:
        d.get("http://127.0.0.1:%s/s/%s/" % (port, token))
        check(d.current_url.endswith("/s/%s/1" % token), "the link opens item 1", d.current_url)
        check("Item 1 of" in d.find_element(By.ID, "progress").text, "the page says where we are")
        total = int(d.find_element(By.ID, "progress").text.split()[-1])
        played = 0
        for k in range(total):
            v = d.find_element(By.ID, "video")
            d.execute_script("arguments[0].play();", v)
            # Played: its clock moves and a frame was decoded.
            ok = True
            try:
                wait.until(lambda drv: drv.execute_script(
                    "return arguments[0].currentTime > 0.3 && arguments[0].videoWidth > 0;", v))
            except Exception:
                ok = False
            played += ok
            if k == 0:
                d.execute_script("arguments[0].pause();", v)
                d.save_screenshot(shot)
            sim, slide, nat = 3 + k % 7, 10 - k % 9, 1 + (2 * k) % 10
            ticks = ["speeds", "chaotic"] if k % 2 == 0 else []
            comment = "seen <b>%d</b> & fine" % k
            d.find_element(By.CSS_SELECTOR, 'input[name="sim"][value="%d"]' % sim).click()
            d.find_element(By.CSS_SELECTOR, 'input[name="slide"][value="%d"]' % slide).click()
            d.find_element(By.CSS_SELECTOR, 'input[name="nat"][value="%d"]' % nat).click()
            for t in ticks:
                d.find_element(By.CSS_SELECTOR, 'input[name="degrade"][value="%s"]' % t).click()
            d.find_element(By.NAME, "comments").send_keys(comment)
            d.find_element(By.ID, "submit").click()
            want = "/s/%s/%s" % (token, k + 2 if k + 1 < total else "done")
            wait.until(lambda drv: drv.current_url.endswith(want))
            answers.append((k + 1, sim, slide, nat, ",".join(ticks), comment))
        check(played == total, "every video played (%d of %d)" % (played, total))
        check("answered all %d items" % total in d.find_element(By.ID, "done").text,
              "the questionnaire ends on the done page")
        # Back to item 1: the answer shown, the comment as text.
        d.get("http://127.0.0.1:%s/s/%s/1" % (port, token))
        ta = d.find_element(By.NAME, "comments")
        check(ta.get_attribute("value") == answers[0][5] and
              not d.find_elements(By.CSS_SELECTOR, "textarea b"),
              "the answered page shows the comment as text", ta.get_attribute("value"))
        check(d.find_element(By.CSS_SELECTOR, 'input[name="sim"][value="%d"]' %
                             answers[0][1]).is_selected(), "and the score given")
        d.get("http://127.0.0.1:%s/s/%s/" % (port, token))
        check(d.current_url.endswith("/s/%s/done" % token), "resuming a finished questionnaire")
    finally:
        d.quit()
    with open("answers.tsv", "w") as f:
        for a in answers:
            f.write("\t".join(str(x) for x in a) + "\n")


if __name__ == "__main__":
    main(*sys.argv[1:])
