"""Test-session isolation: a DDS domain of our own and discovery kept on this host."""
import os

os.environ['ROS_DOMAIN_ID'] = os.environ.get('PDF_PLANNER_TEST_DOMAIN_ID',
                                             str(1 + os.getpid() % 100))
os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
