"""Lead drivers for worlds without traffic: scripted speed profiles and MCAP replay."""

from bas_acc.lead.scripted import LeadProfile, parse_lead_profile

__all__ = ["LeadProfile", "parse_lead_profile"]
