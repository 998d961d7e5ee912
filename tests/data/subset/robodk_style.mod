MODULE MOD_PickPlace

! Written for abscomp's tests in the style of an RoboDK ABB export
! (one flat main routine, joint moves, settings and I/O between them).
! Flattened: tool and speed are declarations, not assignments.

PERS tooldata rdkTool := [TRUE,[[0,0,112.5],[1,0,0,0]],[1.2,[0,0,40],[1,0,0,0],0,0,0]];
VAR speeddata rdkSpeed := [250,180,5000,1080];
VAR zonedata rdkZone := [FALSE,1,1,1,0.1,1,0.1];
CONST jointtarget jApproach := [[12.5,18,24,0,47.5,12.5],[9E9,9E9,9E9,9E9,9E9,9E9]];

PROC main()
    ! Program generated for: IRB 120 (pick and place, 2 parts)
    ConfJ \On;
    ConfL \Off;
    SingArea \Wrist;
    AccSet 60, 60;
    VelSet 100, 1000;
    TPWrite "Pick and place: start";
    Reset doGripper;
    MoveAbsJ [[0,0,0,0,30,0],[9E9,9E9,9E9,9E9,9E9,9E9]],rdkSpeed,rdkZone,rdkTool;
    WaitDI diPartPresent, 1 \MaxTime:=5;
    MoveAbsJ jApproach,rdkSpeed,rdkZone,rdkTool;
    MoveAbsJ [[12.5,24,28,0,37.5,12.5],[9E9,9E9,9E9,9E9,9E9,9E9]],rdkSpeed,fine,rdkTool;
    SetDO doGripper, 1;
    WaitTime 0.25;
    MoveAbsJ jApproach,rdkSpeed,rdkZone,rdkTool;
    MoveAbsJ [[-30,20,20,5,50,-30],[9E9,9E9,9E9,9E9,9E9,9E9]],rdkSpeed,fine,rdkTool;
    SetDO doGripper, 0;
    WaitTime \InPos, 0.25;
    TPWrite "Parts placed: " \Num:=1;
    MoveAbsJ [[0,0,0,0,30,0],[9E9,9E9,9E9,9E9,9E9,9E9]],rdkSpeed,rdkZone,rdkTool;
    TPWrite "Pick and place: done";
ENDPROC
ENDMODULE
