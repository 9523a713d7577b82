"""
The PyBullet Husky simulator, scenarios, indoor sites, expert driver and scripted operator.

Only ``sim_node.py`` imports ROS; everything else runs without it.
"""

from remove_sim.scenario import list_scenarios, load_scenario, Scenario, ScenarioError
from remove_sim.sites import Layout, SiteSpec
from remove_sim.world import HuskyConfig, HuskyWorld, Scan

__all__ = ['HuskyConfig', 'HuskyWorld', 'Layout', 'Scan', 'Scenario', 'ScenarioError',
           'SiteSpec', 'list_scenarios', 'load_scenario']
