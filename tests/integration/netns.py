"""Two "hosts" on one machine: network namespaces joined by a veth pair the test makes.

Each namespace has one end of the pair (10.213.<n>.1 and .2/24) and its own loopback;
DDS discovers over the veth (multicast, ROS_AUTOMATIC_DISCOVERY_RANGE=SUBNET) with the
UDPv4 transport only: Fast DDS's shared-memory transport would join processes of the
same machine past the cut link.  :meth:`TwoHosts.cut` takes the link down, :meth:`restore`
brings it back.  Everything is deleted at :meth:`close` (deleting a namespace deletes its
end of the pair, and with it the pair).
"""
import os
import shutil
import subprocess

import pytest

__all__ = ['TwoHosts']


def _ip(*args, check=True):
    return subprocess.run(['ip', *args], capture_output=True, text=True, check=check)


class TwoHosts:
    def __init__(self, tag):
        """Namespaces ``nftsmc_<tag>_a/_b``; skips the test where namespaces are forbidden."""
        if shutil.which('ip') is None:
            pytest.skip('two-host test: the ip command (iproute2) is not installed')
        self.names = (f'nftsmc_{tag}_a', f'nftsmc_{tag}_b')
        self.links = (f'nfa{tag}'[:15], f'nfb{tag}'[:15])
        subnet = 1 + int(tag) % 250
        self.addresses = (f'10.213.{subnet}.1', f'10.213.{subnet}.2')
        self.made = []
        probe = _ip('netns', 'add', self.names[0], check=False)
        if probe.returncode != 0:
            pytest.skip('two-host test: this machine forbids network namespaces '
                        f'(ip netns add: {probe.stderr.strip()})')
        self.made.append(self.names[0])
        try:
            _ip('netns', 'add', self.names[1])
            self.made.append(self.names[1])
            _ip('link', 'add', self.links[0], 'type', 'veth', 'peer', 'name', self.links[1])
            for name, link, address in zip(self.names, self.links, self.addresses):
                _ip('link', 'set', link, 'netns', name)
                _ip('-n', name, 'addr', 'add', f'{address}/24', 'dev', link)
                _ip('-n', name, 'link', 'set', 'lo', 'up')
                _ip('-n', name, 'link', 'set', link, 'up', 'multicast', 'on')
                self._route_multicast(name, link)
        except BaseException:
            self.close()
            raise

    @staticmethod
    def _route_multicast(name, link):
        # DDS discovery multicasts to 239.255.0.1: route it over the veth
        _ip('-n', name, 'route', 'replace', '224.0.0.0/4', 'dev', link)

    def environment(self, env):
        """``env`` for a node of either host: discovery over the subnet, UDP only."""
        env = dict(env, ROS_AUTOMATIC_DISCOVERY_RANGE='SUBNET', FASTDDS_BUILTIN_TRANSPORTS='UDPv4')
        env.pop('ROS_LOCALHOST_ONLY', None)
        env.pop('FASTRTPS_DEFAULT_PROFILES_FILE', None)     # the loopback profile: not across
        #                                                   the link
        return env

    def command(self, host, argv):
        """argv that runs ``argv`` on ``host`` (0 or 1); ip netns exec execs it in place."""
        return ['ip', 'netns', 'exec', self.names[host], *map(str, argv)]

    def cut(self):
        _ip('-n', self.names[0], 'link', 'set', self.links[0], 'down')

    def restore(self):
        _ip('-n', self.names[0], 'link', 'set', self.links[0], 'up')
        self._route_multicast(self.names[0], self.links[0])   # a downed link loses its routes

    def close(self):
        for name in reversed(self.made):
            _ip('netns', 'del', name, check=False)
        self.made = []


def tag():
    """A short tag no parallel test session uses (namespaces are machine-wide)."""
    return str(os.getpid() % 100000)
