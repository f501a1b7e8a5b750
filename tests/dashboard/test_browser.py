"""The dashboard in a real browser (Debian's chromium, driven by Selenium through
chromedriver) against the real node processes: a realtime loop at the integration tests'
rate, the dashboard executable, and this process reading values back through the nodes'
parameter services.  Every wait is on a condition with a deadline.

Realtime: only "the plot moves" and "a value arrived" are judged here, never how fast; the
loop's exact behaviour under a new x0 is tested on a driven clock (tests/ros/test_x0.py).
With NFTSMC_UPDATE_SCREENSHOTS=1 the screenshot of the page goes to
docs/figures/dashboard.png (the README shows it), else into the test's tmp folder.
"""
import json
import os

import pytest
from selenium import webdriver
from selenium.webdriver.chrome.service import Service
from selenium.webdriver.common.by import By
from selenium.webdriver.common.keys import Keys
from selenium.webdriver.support.ui import WebDriverWait

from nftsmc_bringup.api.processes import stop_processes

from integration.harness import ROOT, Loop, wait_for

pytestmark = pytest.mark.integration

CHROMIUM, CHROMEDRIVER = '/usr/bin/chromium', '/usr/bin/chromedriver'
WAIT = 20.0            # s: the longest any condition may take on a loaded host
SCREENSHOT = ROOT / 'docs' / 'figures' / 'dashboard.png'


class Dashboard:
    """The dashboard executable as a process of the loop's domain, on a free port."""

    def __init__(self, loop, *args):
        self.process = loop.nodes.start('dashboard', args=['--port', '0', *args])
        self.url = loop.nodes.wait_for_line('dashboard', r'dashboard: (http://\S+)',
                                            WAIT).group(1)

    def close(self):
        stop_processes([self.process], 5.0)


@pytest.fixture(scope='module')
def setup(tmp_path_factory):
    """One realtime loop, one dashboard and one browser for the tests of this module."""
    for path in (CHROMIUM, CHROMEDRIVER):
        if not os.path.exists(path):
            pytest.fail(f'{path} is missing: apt-get install chromium chromium-driver '
                        '(scripts/test.sh does)')
    tmp = tmp_path_factory.mktemp('dashboard')
    loop = Loop(tmp)
    dashboard = browser = None
    try:
        dashboard = Dashboard(loop)      # first: it has found every node when the run starts
        loop.start_loop()
        options = webdriver.ChromeOptions()
        options.binary_location = CHROMIUM
        for flag in ('--headless=new', '--no-sandbox', '--disable-gpu', '--disable-quic',
                     '--no-first-run', '--disable-background-networking',
                     '--disable-component-update', '--disable-sync',
                     '--window-size=1500,1000', f'--user-data-dir={tmp / "chromium"}'):
            options.add_argument(flag)
        # the given driver: Selenium Manager downloads nothing
        browser = webdriver.Chrome(service=Service(CHROMEDRIVER), options=options)
        browser.get(dashboard.url)
        yield loop, dashboard, browser
    finally:
        if browser is not None:
            browser.quit()
        if dashboard is not None:
            dashboard.close()
        loop.close()


def until(browser, condition, what):
    return WebDriverWait(browser, WAIT, poll_frequency=0.05).until(
        lambda _: condition(), message=f'waiting for {what}')


def field(browser, node, name):
    return browser.find_element(By.CSS_SELECTOR, f'form[data-node="{node}"] [name="{name}"]')


def alert(browser, node):
    return browser.find_element(By.CSS_SELECTOR, f'form[data-node="{node}"] [role="alert"]')




def forms_ready(browser):
    def ready():
        try:
            return all(field(browser, node, name).is_enabled() for node, name in
                       (('controller', 'kappa'), ('observer', 'beta'), ('plant', 'x0')))
        except Exception:          # not built yet
            return False
    until(browser, ready, 'the forms of controller, observer and plant')


def plots(browser):
    section = browser.find_element(By.ID, 'plots')
    first, last = (section.get_attribute(f'data-{end}-t') for end in ('first', 'last'))
    return {'rows': int(section.get_attribute('data-rows')),
            'first_t': float(first) if first else None,
            'last_t': float(last) if last else None,
            'runs': int(section.get_attribute('data-runs')),
            'first_x': json.loads(section.get_attribute('data-first-x') or 'null'),
            # the current run's first row as the page got it, kept as the window moves on
            'run_first_t': json.loads(section.get_attribute('data-run-first-t') or 'null'),
            'run_first_x': json.loads(section.get_attribute('data-run-first-x') or 'null')}


def type_and_enter(browser, node, name, text):
    element = field(browser, node, name)
    element.clear()
    element.send_keys(text, Keys.ENTER)


def test_the_page_loads_with_a_form_per_node_and_the_plots_move(setup):
    loop, dashboard, browser = setup
    assert browser.title == 'nftsmc dashboard'
    forms_ready(browser)
    for node, name in (('controller', 'kappa'), ('controller', 'eta'), ('observer', 'k'),
                       ('plant', 'x0')):
        assert field(browser, node, name).get_attribute('name') == name
    # built from the node's descriptors: the range of eta, read-only mode, the law's choices
    eta = field(browser, 'controller', 'eta')
    assert (eta.get_attribute('min'), eta.get_attribute('max')) == ('0.5', '1')
    assert not field(browser, 'controller', 'mode').is_enabled()
    law = field(browser, 'controller', 'law')
    assert law.tag_name == 'select' and 'pole_placement' in law.text
    until(browser, lambda: plots(browser)['rows'] > 10, 'samples in the plots')
    first = plots(browser)['last_t']
    until(browser, lambda: plots(browser)['last_t'] > first + 1.0, 'the plots to move on')
    # for the picture, a run the dashboard sees whole (it may have matched the controller's
    # and observer's topics a little after the plant's): Example 1's x0 again
    runs = plots(browser)['runs']
    assert loop.set_parameters('plant', {'x0': [-1.0, 1.5, 1.0]}) == (True, '')
    until(browser, lambda: plots(browser)['runs'] > runs, 'a new run')
    until(browser, lambda: plots(browser)['last_t'] > 2.0, 'two seconds of the run')
    path = SCREENSHOT if os.environ.get('NFTSMC_UPDATE_SCREENSHOTS') == '1' else \
        loop.tmp / 'dashboard.png'
    path.parent.mkdir(parents=True, exist_ok=True)
    assert browser.save_screenshot(str(path))
    assert path.stat().st_size > 10_000


def test_each_loop_nodes_diagnostics_show_as_a_badge_with_its_level(setup):
    loop, _, browser = setup

    def badges():
        # one script: the page sets a badge's level and text in one task, so they are
        # read together (two WebDriver reads can straddle the next report)
        found = browser.execute_script(
            "return Object.fromEntries([...document.querySelectorAll('#health .badge')]"
            ".map(b => [b.id.replace('health-', ''), [b.dataset.level, b.textContent]]))")
        return found if {'plant', 'observer', 'controller'} <= set(found) else None
    for node, (level, text) in until(browser, badges, "every loop node's /diagnostics").items():
        # what the node itself reported: a level of the three, under its name
        assert level in ('OK', 'WARN', 'ERROR') and text == f'{node}: {level}', (node, text)


def test_kappa_set_in_the_page_reaches_the_controller(setup):
    loop, _, browser = setup
    forms_ready(browser)
    type_and_enter(browser, 'controller', 'kappa', '2.5')
    wait_for(lambda: loop.get_parameters('controller', ['kappa'])['kappa'] == 2.5, WAIT,
             'kappa = 2.5 at the controller')
    assert alert(browser, 'controller').text == ''
    until(browser, lambda: field(browser, 'controller', 'kappa').get_attribute('value') == '2.5',
          'the field to show the node value')


def test_a_bad_eta_shows_the_nodes_reason_and_changes_nothing(setup):
    loop, _, browser = setup
    forms_ready(browser)
    before = loop.get_parameters('controller', ['eta'])['eta']
    type_and_enter(browser, 'controller', 'eta', '1.2')
    until(browser, lambda: alert(browser, 'controller').text != '', 'the refusal')
    text = alert(browser, 'controller').text
    # the controller's own reason, as its parameter service gave it
    _, reason = loop.set_parameters('controller', {'eta': 1.2})
    assert reason and reason in text, (text, reason)
    until(browser, lambda: field(browser, 'controller', 'eta').get_attribute('value') ==
          str(before), 'the field to return to the node value')
    assert loop.get_parameters('controller', ['eta'])['eta'] == before


def test_a_change_through_the_parameter_service_shows_in_the_page(setup):
    loop, _, browser = setup
    forms_ready(browser)
    assert loop.set_parameters('observer', {'beta': 1.7}) == (True, '')
    until(browser, lambda: field(browser, 'observer', 'beta').get_attribute('value') == '1.7',
          'beta = 1.7 in the page')


def test_staged_gains_are_applied_together_as_one_atomic_set(setup):
    loop, _, browser = setup
    forms_ready(browser)
    for name, text in (('kappa', '3'), ('gamma', '4')):
        element = field(browser, 'controller', name)
        element.clear()
        element.send_keys(text)
    assert 'staged' in field(browser, 'controller', 'gamma').get_attribute('class')
    browser.find_element(By.ID, 'apply-together').click()
    wait_for(lambda: loop.get_parameters('controller', ['kappa', 'gamma']) ==
             {'kappa': 3.0, 'gamma': 4.0}, WAIT, 'kappa and gamma at the controller')
    # one atomic request that fails changes neither: gamma fine, eta out of range
    for name, text in (('gamma', '5'), ('eta', '0.2')):
        element = field(browser, 'controller', name)
        element.clear()
        element.send_keys(text)
    browser.find_element(By.ID, 'apply-together').click()
    until(browser, lambda: alert(browser, 'controller').text != '', 'the refusal')
    assert loop.get_parameters('controller', ['gamma', 'eta']) == {'gamma': 4.0, 'eta': 0.6}
    until(browser, lambda: field(browser, 'controller', 'gamma').get_attribute('value') == '4',
          'gamma back to the node value')


def test_x0_set_in_the_page_starts_a_run_from_it(setup):
    loop, _, browser = setup
    forms_ready(browser)
    until(browser, lambda: plots(browser)['last_t'] and plots(browser)['last_t'] > 1.0,
          'a run under way')
    runs = plots(browser)['runs']
    type_and_enter(browser, 'plant', 'x0', '0.5, -0.5, 0.25')
    wait_for(lambda: loop.get_parameters('plant', ['x0'])['x0'] == [0.5, -0.5, 0.25], WAIT,
             'x0 at the plant')
    until(browser, lambda: plots(browser)['runs'] > runs, 'the plots to start a new run')
    until(browser, lambda: plots(browser)['run_first_x'] == [0.5, -0.5, 0.25],
          'the new run to start at x0')
    # the plots hold the new run from its own first sample on, at its model time 0 (how
    # far the run got meanwhile is the host's speed, not the page's behaviour: the window
    # may have moved past that sample already)
    assert plots(browser)['run_first_t'] == 0.0
    # the same x0 again (the button): another new run, the same transient
    runs = plots(browser)['runs']
    until(browser, lambda: plots(browser)['last_t'] > 0.5, 'the run to go on')
    browser.find_element(By.ID, 'new-run').click()
    until(browser, lambda: plots(browser)['runs'] > runs, 'another new run')
    until(browser, lambda: plots(browser)['run_first_x'] == [0.5, -0.5, 0.25], 'it starts at x0')


def test_a_setpoint_typed_in_the_page_is_tracked_and_drawn(setup):
    loop, _, browser = setup
    forms_ready(browser)

    def last_r():
        text = browser.find_element(By.ID, 'plots').get_attribute('data-last-r')
        return float(text) if text else None
    assert last_r() is None                      # a regulator draws no r
    assert loop.set_parameters('controller', {'reference': 'topic'})[0]
    entry = browser.find_element(By.ID, 'setpoint')
    entry.clear()
    entry.send_keys('0.5', Keys.ENTER)
    # page -> dashboard -> the controller's reference topic -> reference_state -> page: r
    # climbs through the filter toward the setpoint (half of it about 1.8 s after)
    until(browser, lambda: (last_r() or 0.0) > 0.25, 'r drawn climbing to the setpoint')
    assert alert(browser, 'controller').text == ''
    assert loop.set_parameters('controller', {'reference': 'none'})[0]
    until(browser, lambda: last_r() is None, 'r gone once the controller tracks none')


def test_the_controller_is_deactivated_and_activated_again_from_the_page(setup):
    # last in the module: the loop runs without its controller for a while
    loop, _, browser = setup
    from nftsmc_bringup.api.lifecycle import LifecycleTool

    def shown(node):
        return browser.execute_script(
            f"const b = document.getElementById('lifecycle-{node}'); "
            "return b ? b.dataset.lifecycle : null")

    def at_the_node(node):
        tool = LifecycleTool(node, WAIT, context=loop.context)
        try:
            return tool.state()
        finally:
            tool.close()

    def plant_status():
        return browser.find_element(By.ID, 'plant-status').text
    for node in ('plant', 'observer', 'controller'):
        until(browser, lambda: shown(node) == 'active', f'the {node} shown active')
    switch = browser.find_element(By.ID, 'controller-switch')
    until(browser, lambda: switch.is_enabled() and switch.text == 'Deactivate controller',
          'the switch offering to deactivate')
    switch.click()
    until(browser, lambda: shown('controller') == 'inactive', 'the controller shown inactive')
    assert at_the_node('controller') == 'inactive'
    until(browser, lambda: plant_status() == 'plant: safe (controller inactive)',
          "the plant's safe command shown with its reason")
    until(browser, lambda: switch.is_enabled() and switch.text == 'Activate controller',
          'the switch offering to activate')
    switch.click()
    until(browser, lambda: shown('controller') == 'active', 'the controller shown active')
    assert at_the_node('controller') == 'active'
    until(browser, lambda: plant_status() == 'plant: running (commands back)',
          'commands back at the plant')
