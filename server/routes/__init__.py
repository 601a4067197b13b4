"""Thin routers under ``/api/v1``; database logic lives in :mod:`server.crud`."""

from fastapi import APIRouter

from . import (
    artifacts,
    calibrations,
    figures,
    health,
    jobs,
    motors,
    result_figures,
    results,
    waveforms,
)

api_router = APIRouter(prefix="/api/v1")
for _module in (
    health,
    motors,
    waveforms,
    jobs,
    results,
    calibrations,
    artifacts,
    figures,
    result_figures,
):
    api_router.include_router(_module.router)

__all__ = ["api_router"]
