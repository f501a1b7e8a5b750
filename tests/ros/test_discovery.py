"""The product's DDS settings (nftsmc_ros.discovery): loopback UDP without shared memory unless
the user chose, and the profile that says it."""
import os
import subprocess
import sys
import xml.etree.ElementTree as ET

import pytest

from nftsmc_ros.discovery import PROFILE, discovery_settings

NS = {'f': 'http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles'}


def test_with_nothing_chosen_the_range_leaves_the_transports_to_the_loopback_profile():
    assert discovery_settings({}) == {'ROS_AUTOMATIC_DISCOVERY_RANGE': 'SYSTEM_DEFAULT',
                                      'FASTRTPS_DEFAULT_PROFILES_FILE': PROFILE}
    assert discovery_settings({'RMW_IMPLEMENTATION': 'rmw_fastrtps_cpp'}) == \
        discovery_settings({})


@pytest.mark.parametrize('choice', [
    {'FASTRTPS_DEFAULT_PROFILES_FILE': '/etc/mine.xml'},
    {'FASTDDS_DEFAULT_PROFILES_FILE': '/etc/mine.xml'},
    {'FASTDDS_BUILTIN_TRANSPORTS': 'UDPv4'},
    {'RMW_IMPLEMENTATION': 'rmw_cyclonedds_cpp'}])
def test_a_users_profile_transport_or_rmw_is_kept_with_discovery_on_this_host(choice):
    assert discovery_settings(choice) == {'ROS_AUTOMATIC_DISCOVERY_RANGE': 'LOCALHOST'}


@pytest.mark.parametrize('range_', ['LOCALHOST', 'SUBNET', 'OFF'])
def test_a_range_the_user_set_is_left_as_it_is(range_):
    assert discovery_settings({'ROS_AUTOMATIC_DISCOVERY_RANGE': range_,
                               'FASTDDS_BUILTIN_TRANSPORTS': 'UDPv4'}) == {}


def test_the_profile_is_udp_on_loopback_only_with_no_builtin_transport():
    root = ET.parse(PROFILE).getroot()
    (descriptor,) = root.findall('.//f:transport_descriptor', NS)
    assert descriptor.find('f:type', NS).text == 'UDPv4'
    assert [a.text for a in descriptor.findall('f:interfaceWhiteList/f:address', NS)] == \
        ['127.0.0.1']
    (participant,) = root.findall('.//f:participant', NS)
    assert participant.get('is_default_profile') == 'true'
    rtps = participant.find('f:rtps', NS)
    assert rtps.find('f:useBuiltinTransports', NS).text == 'false'
    assert [t.text for t in rtps.findall('f:userTransports/f:transport_id', NS)] == \
        [descriptor.find('f:transport_id', NS).text]
    assert [a.text for a in rtps.findall('.//f:initialPeersList//f:address', NS)] == \
        ['127.0.0.1']


def test_the_module_prints_the_settings_as_export_lines_for_a_shell():
    env = {k: v for k, v in os.environ.items()
           if k not in ('ROS_AUTOMATIC_DISCOVERY_RANGE', 'FASTRTPS_DEFAULT_PROFILES_FILE',
                        'FASTDDS_DEFAULT_PROFILES_FILE', 'FASTDDS_BUILTIN_TRANSPORTS',
                        'RMW_IMPLEMENTATION')}
    # where the package is, as a sourced overlay's PYTHONPATH has it
    env['PYTHONPATH'] = os.path.dirname(os.path.dirname(PROFILE))
    out = subprocess.run([sys.executable, '-m', 'nftsmc_ros.discovery'], env=env,
                         capture_output=True, text=True, check=True).stdout
    assert out.splitlines() == ['export ROS_AUTOMATIC_DISCOVERY_RANGE=SYSTEM_DEFAULT',
                                f'export FASTRTPS_DEFAULT_PROFILES_FILE={PROFILE}']
    chosen = subprocess.run([sys.executable, '-m', 'nftsmc_ros.discovery'],
                            env={**env, 'ROS_AUTOMATIC_DISCOVERY_RANGE': 'SUBNET'},
                            capture_output=True, text=True, check=True).stdout
    assert chosen == ''
